"""T-S fuzzy PDC controller for the electronic throttle."""
