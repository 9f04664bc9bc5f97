description: ''
duration: 1.1
seed: 132234492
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
  sensor.noise_std: 0.0003134760101282337
  sensor.resolution: 0.0004
  theta_init: 0.8
  disturbance.step_time: 0.5
  disturbance.step_kind: knock
  disturbance.step_amplitude: -0.05
  J: 0.0021641738823225828
  B: 0.009933907103922312
  Kt: 0.3208026150085654
  Kv: 0.3208026150085654
  R: 1.6671382909919772
  L: 0.0012371297162849394
  m1: 0.07444641243692553
  D: 0.4652239869630957
  Fs: 0.30515922966123776
  theta0: 0.10933208921351995
  v_supply: 9.89567063971676
reference:
  kind: csv
  csv_path: case-2039.csv
observer:
  strategy: nuio
  v_supply: 9.89567063971676
controller:
  strategy: tracking
  v_supply: 9.89567063971676
