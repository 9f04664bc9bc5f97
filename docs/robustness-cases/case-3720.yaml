description: ''
duration: 0.8999999999999999
seed: 778861262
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
  sensor.noise_std: 0.0003987704452575079
  sensor.resolution: 0.0004
  theta_init: 0.79
  J: 0.0018830264349050253
  B: 0.007539504503040519
  Kt: 0.441805956954834
  Kv: 0.441805956954834
  R: 1.587294678998889
  L: 0.0015200255309074946
  m1: 0.08624228142650792
  D: 0.465935189145605
  Fs: 0.2626095735450459
  theta0: 0.09133531695433045
  v_supply: 13.608034921620224
reference:
  kind: csv
  csv_path: case-3720.csv
observer:
  strategy: nuio
  v_supply: 13.608034921620224
controller:
  strategy: tracking
  v_supply: 13.608034921620224
