description: ''
duration: 0.7
seed: 311728512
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
  sensor.noise_std: 0.0003185022822592841
  sensor.resolution: 0.0004
  theta_init: 0.05
  J: 0.0016940617851656772
  B: 0.008257834646543435
  Kt: 0.43842231309492535
  Kv: 0.43842231309492535
  R: 1.3098443590551585
  L: 0.001797908709610253
  m1: 0.0809262532634916
  D: 0.41981198213187937
  Fs: 0.23061337273522658
  theta0: 0.09414327069757322
  v_supply: 9.00774648406391
reference:
  kind: csv
  csv_path: case-3780.csv
observer:
  strategy: nuio
  v_supply: 9.00774648406391
controller:
  strategy: tracking
  v_supply: 9.00774648406391
