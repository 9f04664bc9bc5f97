# The paper's Table 1 (Gritli et al., IJCCC 13(5) 2018): coefficients of the
# reduced model (12). Kept to reproduce the paper's LMI design only. It is not a
# usable plant: the input gain b = -a23/a33 = -30.04 1/(V s^2) against the
# preload lam = 2107 rad/s^2 needs |u| >= 70 V just to leave limp-home (supply
# 12 V), and a21 = +1/18 is a destabilising (wrong-sign) spring term.
# x10 (theta0) is not given by the paper; 0.1 rad matches its x0 = [0.1, 0].
/**:
  ros__parameters:
    model: reduced
    a21: 0.0555555555555556   # 1/18
    a22: -1680.1
    a23: -32.9820
    a32: -0.0245
    a33: -1.0980
    mu: 474.38
    lam: 2107.3
    x10: 0.1
    v_supply: 12.0
    theta_min: 0.0
    theta_max: 1.5707963267948966
