# Bosch DV-E5 class electronic throttle body, referred to the plate shaft.
# Source: Loh, R. N. K.; Thanom, W.; Pyko, J. S.; Lee, A. (2013), "Electronic
# throttle control system: modeling, identification and model-based control
# designs", Engineering 5, 587-600 (open access); the same values are used in
# public ETC simulation code. Hard stops and theta0 per ../shared/DESIGN.md.
# Load into the plant node with: etv-plant --ros-args --params-file THIS_FILE
/**:
  ros__parameters:
    model: physical
    J: 0.0021          # kg m^2, plate-side inertia (Loh et al. 2013)
    B: 0.0088          # N m s/rad, viscous damping (Loh et al. 2013)
    Kt: 0.383          # N m/A, torque constant incl. gear (Loh et al. 2013)
    Kv: 0.383          # V s/rad, back-EMF constant incl. gear (Loh et al. 2013)
    R: 1.5             # ohm, armature resistance (Loh et al. 2013)
    L: 0.0015          # H, armature inductance (Loh et al. 2013)
    m1: 0.087          # N m/rad, return-spring gain (Loh et al. 2013)
    D: 0.396           # N m, limp-home spring preload (Loh et al. 2013)
    Fs: 0.284          # N m, Coulomb friction (Loh et al. 2013)
    theta0: 0.1        # rad, limp-home angle (5-7 deg on production bodies)
    theta_min: -0.05   # rad, lower hard stop, just outside the 0..pi/2 reference range
    theta_max: 1.65    # rad, upper hard stop, just outside the 0..pi/2 reference range
    v_supply: 12.0     # V, vehicle supply
    gear_ratio: 28.0   # motor/plate speed ratio, only used for motor-side figures
