description: ''
duration: 0.7
seed: 359444973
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
  sensor.noise_std: 0.0003780204826003952
  sensor.resolution: 0.0004
  theta_init: 0.05
  J: 0.002442748540849103
  B: 0.0070452737645000174
  Kt: 0.3407976443532051
  Kv: 0.3407976443532051
  R: 1.2991483794248424
  L: 0.0012424204771667117
  m1: 0.09373604846605266
  D: 0.4041828730049977
  Fs: 0.24596013394828672
  theta0: 0.09714329155750573
  v_supply: 11.941331358488686
reference:
  kind: csv
  csv_path: case-2484.csv
observer:
  strategy: nuio
  v_supply: 11.941331358488686
controller:
  strategy: tracking
  v_supply: 11.941331358488686
