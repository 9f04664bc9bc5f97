description: PWM 0.3 <-> 0.6 rad at 1 Hz
duration: 2.0
seed: 644318374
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
  sensor.noise_std: 0.00020874412784242249
  sensor.resolution: 0.0004
  J: 0.002466125609679557
  B: 0.008542593781560677
  Kt: 0.4016696097028729
  Kv: 0.4016696097028729
  R: 1.4942225519478656
  L: 0.0017665228339863001
  m1: 0.07337665424008268
  D: 0.3577850681563904
  Fs: 0.3073790296584606
  theta0: 0.10457762811550185
  v_supply: 11.595335572006976
reference:
  kind: pwm
  offset: 0.3
  amplitude: 0.3
  frequency: 1.0
observer: {}
controller: {}
