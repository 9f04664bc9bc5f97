description: PWM 0 <-> pi/2 at 1 Hz (supply-limited moves)
duration: 2.0
seed: 894354064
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
  sensor.noise_std: 0.00021308534028853342
  sensor.resolution: 0.0004
  J: 0.0017919313232780414
  B: 0.010376615302245814
  Kt: 0.42811464187652215
  Kv: 0.42811464187652215
  R: 1.3529399418529962
  L: 0.001599753098246622
  m1: 0.07089899036450024
  D: 0.40022975369132197
  Fs: 0.3361682031076854
  theta0: 0.09779256517253382
  v_supply: 9.20873260542376
reference:
  kind: pwm
  offset: 0.0
  amplitude: 1.5707963267948966
  frequency: 1.0
observer: {}
controller: {}
