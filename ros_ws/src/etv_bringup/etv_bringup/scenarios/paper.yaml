description: the paper's Section 4 scenario (PWM 0..pi/2 at 0.2 Hz, d(t), a knock on the plate at 6 s)
duration: 10.0
seed: 1
rate_hz: 1000.0
params: dv-e5
design: {variant: offset}
plant:
  theta_init: 0.1                       # x0 = [0.1, 0]
  disturbance.d_std: 1.0e-5             # white Gaussian d(t), held per 1 ms tick
  disturbance.d_direction: [1000.0, 1000.0]   # the paper's D = 1e3 [1; 1]
  disturbance.step_time: 6.0            # the paper's step perturbation at t = 6 s, as a knock:
  disturbance.step_kind: knock          # a torque pulse on the plate (etv_plant.disturbance)
  disturbance.step_amplitude: -0.05     # N m s, closing (plate at pi/2): a 24 rad/s kick,
  disturbance.step_width: 1.0e-3        # over 1 ms; the plate swings 0.16 rad away
  sensor.noise_std: 2.0e-4              # rad, Hall-effect sensor noise
  sensor.resolution: 4.0e-4             # rad, 12 bit over the 1.7 rad travel
reference:
  kind: pwm
  amplitude: 1.5707963267948966
  offset: 0.0
  frequency: 0.2
  duty: 0.5
controller: {}
observer: {}
