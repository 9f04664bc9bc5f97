description: ''
duration: 1.1
seed: 601484626
rate_hz: 1000.0
params: dv-e5
design: {}
nodes:
- plant
- reference
- observer
- controller
plant:
  disturbance.d_std: 1.0e-05
  disturbance.d_direction:
  - 1000.0
  - 1000.0
  sensor.noise_std: 0.00018443408291031916
  sensor.resolution: 0.0004
  theta_init: 0.8
  disturbance.step_time: 0.5
  disturbance.step_kind: knock
  disturbance.step_amplitude: -0.05
  J: 0.0022932046611841166
  B: 0.009852131270035742
  Kt: 0.3172436194404204
  Kv: 0.3172436194404204
  R: 1.6835849360805604
  L: 0.0013096446461999243
  m1: 0.0973113893569158
  D: 0.38169313399944627
  Fs: 0.3383770063166239
  theta0: 0.08511535931054295
  v_supply: 9.239113336066408
reference:
  kind: csv
  csv_path: case-2903.csv
observer:
  strategy: nuio
  v_supply: 9.239113336066408
controller:
  strategy: tracking
  v_supply: 9.239113336066408
