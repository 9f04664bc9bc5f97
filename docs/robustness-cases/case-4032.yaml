description: ''
duration: 0.8999999999999999
seed: 382839104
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
  sensor.noise_std: 0.00035984646001487595
  sensor.resolution: 0.0004
  theta_init: 0.79
  J: 0.0023609281239804817
  B: 0.01023928719082766
  Kt: 0.44647807308466336
  Kv: 0.44647807308466336
  R: 1.2277236004700907
  L: 0.0017783050438648271
  m1: 0.07374133656245488
  D: 0.33800298232124065
  Fs: 0.29312298005552634
  theta0: 0.11547158031760103
  v_supply: 14.04309384485304
reference:
  kind: csv
  csv_path: case-4032.csv
observer:
  strategy: nuio
  v_supply: 14.04309384485304
controller:
  strategy: tracking
  v_supply: 14.04309384485304
