description: PWM 0 <-> pi/2 at 1 Hz (supply-limited moves)
duration: 2.0
seed: 961933356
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
  sensor.noise_std: 0.00038179832577592634
  sensor.resolution: 0.0004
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
  kind: pwm
  offset: 0.0
  amplitude: 1.5707963267948966
  frequency: 1.0
observer: {}
controller: {}
