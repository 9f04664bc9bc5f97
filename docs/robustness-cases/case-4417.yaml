description: ''
duration: 0.8999999999999999
seed: 885927258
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
  sensor.noise_std: 0.00034205277324547993
  sensor.resolution: 0.0004
  theta_init: 0.79
  J: 0.0019184274310745728
  B: 0.008432694130442928
  Kt: 0.3983866069601694
  Kv: 0.3983866069601694
  R: 1.4042811263980357
  L: 0.0012204767319936645
  m1: 0.0698318829966784
  D: 0.3961010899302177
  Fs: 0.24171651411703157
  theta0: 0.09613421446827955
  v_supply: 14.817910209346712
reference:
  kind: csv
  csv_path: case-4417.csv
observer:
  strategy: nuio
  v_supply: 14.817910209346712
controller:
  strategy: tracking
  v_supply: 14.817910209346712
