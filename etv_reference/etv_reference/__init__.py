"""Reference generator (PWM, step, ramp, sine, CSV profile) for the throttle angle."""
