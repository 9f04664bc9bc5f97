description: PWM 0 <-> pi/2 at 1 Hz (supply-limited moves)
duration: 2.0
seed: 16345995
rate_hz: 1000.0
params: dv-e5
design:
  variant: offset
nodes:
- plant
- reference
- observer
- controller
plant:
  theta_init: 0.1
  disturbance.d_std: 1.0e-05
  disturbance.d_direction:
  - 1000.0
  - 1000.0
  sensor.noise_std: 0.0003702655636777483
  sensor.resolution: 0.0004
  J: 0.0018319750920288815
  B: 0.009518569575151082
  Kt: 0.4442948002888317
  Kv: 0.4442948002888317
  R: 1.3723571137570447
  L: 0.0014093092894844068
  m1: 0.09688746511179135
  D: 0.39164996252085266
  Fs: 0.3379004938425737
  theta0: 0.10871717161458072
  v_supply: 9.774457394791273
reference:
  kind: pwm
  offset: 0.0
  amplitude: 1.5707963267948966
  frequency: 1.0
observer: {}
controller: {}
