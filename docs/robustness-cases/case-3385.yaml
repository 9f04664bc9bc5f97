description: ''
duration: 0.8999999999999999
seed: 885051346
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
  sensor.noise_std: 0.0003973916393222583
  sensor.resolution: 0.0004
  theta_init: 0.79
  J: 0.0024582589400622265
  B: 0.009744345177108994
  Kt: 0.43955317813958855
  Kv: 0.43955317813958855
  R: 1.3300362614602763
  L: 0.0012454605534396633
  m1: 0.09499186745980195
  D: 0.3861217938116835
  Fs: 0.29123837239260003
  theta0: 0.11968280575602651
  v_supply: 13.944298226355787
reference:
  kind: csv
  csv_path: case-3385.csv
observer:
  strategy: nuio
  v_supply: 13.944298226355787
controller:
  strategy: tracking
  v_supply: 13.944298226355787
