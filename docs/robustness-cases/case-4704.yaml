description: ''
duration: 0.8999999999999999
seed: 71404211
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
  sensor.noise_std: 0.0003941900644075953
  sensor.resolution: 0.0004
  theta_init: 0.79
  J: 0.0018432482676714044
  B: 0.007080814081892086
  Kt: 0.42644701804928187
  Kv: 0.42644701804928187
  R: 1.3386545592617245
  L: 0.0012286643539221418
  m1: 0.09642403638258709
  D: 0.4388612903694011
  Fs: 0.2302923481666497
  theta0: 0.1159931604849217
  v_supply: 12.23692254539704
reference:
  kind: csv
  csv_path: case-4704.csv
observer:
  strategy: nuio
  v_supply: 12.23692254539704
controller:
  strategy: tracking
  v_supply: 12.23692254539704
