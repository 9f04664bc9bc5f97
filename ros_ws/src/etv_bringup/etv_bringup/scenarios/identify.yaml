description: "excitation for etv-identify (9.6 s): steps, a chirp, a sine and ramps through limp-home, followed in closed loop by the PID"
# The plate follows identify.csv (tools/identify_profile.py) in closed loop, so every move
# ends at a target inside 0..1.4 rad, away from the stops (-0.05, 1.65 rad): no slamming
# into a stop at full voltage on a real body. The PID reads the measured angle only and
# does not depend on the body's model being right; the observer's residual monitor
# compares the angle with the *nominal* model, which an unidentified body does not follow,
# so its threshold is raised to 0.2 rad (a gross sensor fault still trips it).
# Identify from the bag:  etv-identify BAG --out params.yaml   (docs/IDENTIFY.md)
duration: 9.6
seed: 1
rate_hz: 1000.0
params: dv-e5
design: {variant: offset}
plant:
  theta_init: 0.1                       # at rest at limp-home (theta0 of dv-e5)
  disturbance.d_std: 1.0e-5             # the paper's d(t), as in the paper scenario
  disturbance.d_direction: [1000.0, 1000.0]
  sensor.noise_std: 2.0e-4              # rad, Hall-effect sensor noise
  sensor.resolution: 4.0e-4             # rad, 12 bit over the 1.7 rad travel
reference:
  kind: csv
  csv_path: identify.csv                # beside this file
observer:
  residual.threshold: 0.2
controller:
  strategy: pid
  pid_omega: 60.0                       # a slow PID (150 nominal): no chatter on a body with 4x the nominal motor gain
