description: ''
duration: 0.8999999999999999
seed: 1052126714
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
  sensor.noise_std: 0.000309547674511542
  sensor.resolution: 0.0004
  theta_init: 0.79
  J: 0.002363541623644922
  B: 0.010101801515850392
  Kt: 0.44249366720988165
  Kv: 0.44249366720988165
  R: 1.2292406617492582
  L: 0.0016863801689204893
  m1: 0.09862598035642046
  D: 0.34359740243362435
  Fs: 0.2994949965105615
  theta0: 0.11163291834657568
  v_supply: 9.89927547647411
reference:
  kind: csv
  csv_path: case-673.csv
observer:
  strategy: nuio
  v_supply: 9.89927547647411
controller:
  strategy: tracking
  v_supply: 9.89927547647411
