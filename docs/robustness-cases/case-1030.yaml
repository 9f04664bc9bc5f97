description: PWM 0.3 <-> 0.6 rad at 1 Hz
duration: 2.0
seed: 353981059
rate_hz: 1000.0
params: dv-e5
design:
  variant: offset
nodes:
- plant
- reference
- observer
- controller
plant:
  theta_init: 0.1
  disturbance.d_std: 1.0e-05
  disturbance.d_direction:
  - 1000.0
  - 1000.0
  sensor.noise_std: 0.00036339626935444157
  sensor.resolution: 0.0004
  J: 0.0019208851541601634
  B: 0.008851820696603691
  Kt: 0.37186670477463063
  Kv: 0.37186670477463063
  R: 1.5499009586091013
  L: 0.0012869730986763053
  m1: 0.074109820744619
  D: 0.341146765795173
  Fs: 0.265968850260612
  theta0: 0.11998609716252351
  v_supply: 15.86474483539719
reference:
  kind: pwm
  offset: 0.3
  amplitude: 0.3
  frequency: 1.0
observer: {}
controller: {}
