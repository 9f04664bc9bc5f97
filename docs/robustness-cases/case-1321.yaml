description: ''
duration: 0.8999999999999999
seed: 790729372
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
  sensor.noise_std: 0.00024371289625054734
  sensor.resolution: 0.0004
  theta_init: 0.79
  J: 0.0021853564207386426
  B: 0.0074263336846979305
  Kt: 0.33172808620902694
  Kv: 0.33172808620902694
  R: 1.22990408406788
  L: 0.0016320562236426786
  m1: 0.08017128227057119
  D: 0.3456069194399865
  Fs: 0.25495405378157276
  theta0: 0.08908154672898957
  v_supply: 15.557273732048108
reference:
  kind: csv
  csv_path: case-1321.csv
observer:
  strategy: nuio
  v_supply: 15.557273732048108
controller:
  strategy: tracking
  v_supply: 15.557273732048108
