description: PWM 0.05 <-> 0.15 rad at 1 Hz (across limp-home, where spring and preload
  flip)
duration: 2.0
seed: 339293245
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
  sensor.noise_std: 0.00031670913566774086
  sensor.resolution: 0.0004
  J: 0.0021913332732880824
  B: 0.009536678844280727
  Kt: 0.3808464375947594
  Kv: 0.3808464375947594
  R: 1.4235433681002077
  L: 0.001263314187249433
  m1: 0.08007447143625966
  D: 0.3813822575738829
  Fs: 0.23649339890934168
  theta0: 0.11857123915788488
  v_supply: 11.447781971740888
reference:
  kind: pwm
  offset: 0.05
  amplitude: 0.09999999999999999
  frequency: 1.0
observer: {}
controller: {}
