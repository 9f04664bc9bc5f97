description: ''
duration: 0.8999999999999999
seed: 271207000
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
  sensor.noise_std: 0.00038185091860821937
  sensor.resolution: 0.0004
  theta_init: 0.79
  J: 0.00245662492796731
  B: 0.00812677057320988
  Kt: 0.36715979534601706
  Kv: 0.36715979534601706
  R: 1.2793313158619415
  L: 0.0016645873537592549
  m1: 0.08275141698623573
  D: 0.34030296315785596
  Fs: 0.2711752060299662
  theta0: 0.09712860773576092
  v_supply: 11.536169635377423
reference:
  kind: csv
  csv_path: case-505.csv
observer:
  strategy: nuio
  v_supply: 11.536169635377423
controller:
  strategy: tracking
  v_supply: 11.536169635377423
