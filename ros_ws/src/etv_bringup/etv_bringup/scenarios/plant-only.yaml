description: the plant alone, no controller (the watchdog holds 0 V), from 1.2 rad back to limp-home
duration: 2.0
seed: 1
rate_hz: 1000.0
params: dv-e5
plant:
  theta_init: 1.2
  wait_for_command: false
nodes: [plant]
