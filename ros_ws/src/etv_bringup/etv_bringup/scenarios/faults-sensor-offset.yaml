description: "+0.1 rad sensor offset from 1 s: one sensor cannot tell it from a knock; seen when the plate, told to close, rests on its stop"
duration: 4.0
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
  fault.sensor_offset_time: 1.0
  fault.sensor_offset_value: 0.1            # rad
reference:
  kind: pwm
  amplitude: 1.5707963267948966
  offset: 0.0
  frequency: 0.2
  duty: 0.5
observer: {}               # residual.*: detection thresholds (etv_observer.residual)
controller: {}             # fallback_ticks: ticks of invalid input before the safe 0 V
