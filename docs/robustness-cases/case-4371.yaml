description: ''
duration: 0.8999999999999999
seed: 54072178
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
  sensor.noise_std: 0.0003320518192295323
  sensor.resolution: 0.0004
  theta_init: 0.65
  J: 0.0024689711547533485
  B: 0.007771149564057884
  Kt: 0.31997461321142845
  Kv: 0.31997461321142845
  R: 1.7670924822424021
  L: 0.0014295552263950068
  m1: 0.08417874362020415
  D: 0.42146824295424073
  Fs: 0.2634083617948123
  theta0: 0.11882312853215155
  v_supply: 9.298719154438823
reference:
  kind: csv
  csv_path: case-4371.csv
observer:
  strategy: nuio
  v_supply: 9.298719154438823
controller:
  strategy: tracking
  v_supply: 9.298719154438823
