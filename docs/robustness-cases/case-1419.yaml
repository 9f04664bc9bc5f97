description: ''
duration: 0.8999999999999999
seed: 219168409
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
  sensor.noise_std: 0.0003599762924781837
  sensor.resolution: 0.0004
  theta_init: 0.65
  J: 0.0024104519261305894
  B: 0.008574699706773214
  Kt: 0.30893685053251574
  Kv: 0.30893685053251574
  R: 1.7340653572758822
  L: 0.0016330694319128692
  m1: 0.09419841740010462
  D: 0.42007377641802784
  Fs: 0.2477689990972614
  theta0: 0.09358091663539986
  v_supply: 14.38080262872143
reference:
  kind: csv
  csv_path: case-1419.csv
observer:
  strategy: nuio
  v_supply: 14.38080262872143
controller:
  strategy: tracking
  v_supply: 14.38080262872143
