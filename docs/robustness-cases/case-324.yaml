description: PWM 0 <-> pi/2 at 1 Hz (supply-limited moves)
duration: 2.0
seed: 641770047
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
  sensor.noise_std: 0.0002216216507399632
  sensor.resolution: 0.0004
  J: 0.0020177290641321182
  B: 0.00830880724866655
  Kt: 0.37860018957527464
  Kv: 0.37860018957527464
  R: 1.7882129518787035
  L: 0.001674900627041805
  m1: 0.09026985974599612
  D: 0.3285438281738298
  Fs: 0.26392067185833185
  theta0: 0.09265217298050464
  v_supply: 9.948699322504766
reference:
  kind: pwm
  offset: 0.0
  amplitude: 1.5707963267948966
  frequency: 1.0
observer: {}
controller: {}
