description: 0 V applied whatever the command from 1 s for 0.5 s; the residual sees it, limp-home
duration: 3.0
seed: 1
rate_hz: 1000.0
params: dv-e5
design: {variant: offset}
plant:
  theta_init: 0.1
  disturbance.d_std: 1.0e-5
  disturbance.d_direction: [1000.0, 1000.0]
  sensor.noise_std: 2.0e-4
  sensor.resolution: 4.0e-4
  fault.actuator_loss_time: 1.0
  fault.actuator_loss_duration: 0.5
reference:
  kind: pwm
  amplitude: 1.5707963267948966
  offset: 0.0
  frequency: 0.2
  duty: 0.5
observer: {}               # residual.*: detection thresholds (etv_observer.residual)
controller: {}             # fallback_ticks: ticks of invalid input before the safe 0 V
