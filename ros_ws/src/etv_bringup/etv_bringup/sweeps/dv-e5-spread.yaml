# Production spread of a DV-E5 class body: every physical parameter +-20 % around the
# set the gains are designed for (uniform, independent; Kv drawn with Kt, equal in SI),
# the supply anywhere in 9-16 V (the ECU's saturation follows it), the angle sensor's
# noise 1e-4 .. 4e-4 rad; every body runs the envelope benchmark's cases that carry its
# goals (small, large and full-range steps, into and across limp-home, the two sines with
# an RMS goal, the knock) with each strategy: 200 x 8 x 3 = 4800 case runs, 615 s on the
# 2 loaded cores (`cases: [all]` runs all 39, about 7 x longer). `etv-sweep dv-e5-spread`.
description: dv-e5 +-20 % on every parameter, supply 9-16 V
cases:
  - step 0.02 mid
  - step 0.3 mid
  - step 0 <-> pi/2
  - limp-home 0.3 -> 0.02
  - limp-home 0.05 -> 0.15
  - sine 1 Hz
  - sine 5 Hz
  - knock at 0.8 rad
strategies: [ts-pdc, switched-uio, pid]
samples: 200
seeds: 1
seed: 1
vary:
  J: {spread: 0.2}
  B: {spread: 0.2}
  Kt: {spread: 0.2}
  Kv: {same_as: Kt}
  R: {spread: 0.2}
  L: {spread: 0.2}
  m1: {spread: 0.2}
  D: {spread: 0.2}
  Fs: {spread: 0.2}
  theta0: {spread: 0.2}
  v_supply: {uniform: [9.0, 16.0]}
  sensor.noise_std: {uniform: [1.0e-4, 4.0e-4]}
