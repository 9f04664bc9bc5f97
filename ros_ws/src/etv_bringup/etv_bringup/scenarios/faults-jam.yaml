description: "actuator lost from 3 s while the demand is 0: the plate rests at limp-home, the level-2 monitor's jam"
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
  fault.actuator_loss_time: 3.0
  fault.actuator_loss_duration: 10.0
reference:
  kind: pwm
  amplitude: 1.5707963267948966
  offset: 0.0
  frequency: 0.2
  duty: 0.5
observer: {}
controller: {}             # monitor.*: the level-2 monitor (etv_controller.monitor)
