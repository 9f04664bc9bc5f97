description: ''
duration: 0.8999999999999999
seed: 1061303675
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
  sensor.noise_std: 0.00021922815089789717
  sensor.resolution: 0.0004
  theta_init: 0.79
  J: 0.0018424116735074696
  B: 0.009932776116156238
  Kt: 0.42485804528431564
  Kv: 0.42485804528431564
  R: 1.3024060620023008
  L: 0.001401524344665611
  m1: 0.07696267289378488
  D: 0.4002016814446152
  Fs: 0.24681064784636042
  theta0: 0.09347208345821803
  v_supply: 15.64928845162579
reference:
  kind: csv
  csv_path: case-168.csv
observer:
  strategy: nuio
  v_supply: 15.64928845162579
controller:
  strategy: tracking
  v_supply: 15.64928845162579
