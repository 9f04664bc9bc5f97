description: ''
duration: 1.1
seed: 961933356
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
  sensor.noise_std: 0.00038179832577592634
  sensor.resolution: 0.0004
  theta_init: 0.0
  J: 0.0016903603096984022
  B: 0.008237363308306198
  Kt: 0.4564317242898787
  Kv: 0.4564317242898787
  R: 1.221567415390553
  L: 0.0015659085866420038
  m1: 0.07280588043572131
  D: 0.3641415021946846
  Fs: 0.3100482285225303
  theta0: 0.08606833661344264
  v_supply: 10.446656695015019
reference:
  kind: csv
  csv_path: case-1520.csv
observer:
  strategy: nuio
  v_supply: 10.446656695015019
controller:
  strategy: tracking
  v_supply: 10.446656695015019
