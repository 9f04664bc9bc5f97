description: "sensor 2 off by 0.2 rad from 1 s while the plate holds pi/2: the level-2 monitor's sensor disagreement"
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
  sensor2.noise_std: 2.0e-4             # rad, the second sensor (opposite slope)
  sensor2.resolution: 4.0e-4
  fault.sensor2_offset_time: 1.0
  fault.sensor2_offset_value: 0.2          # rad
reference:
  kind: pwm
  amplitude: 1.5707963267948966
  offset: 0.0
  frequency: 0.2
  duty: 0.5
observer: {}
controller: {}             # monitor.*: the level-2 monitor (etv_controller.monitor)
