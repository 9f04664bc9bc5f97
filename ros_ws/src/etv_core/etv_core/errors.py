"""Domain errors of the suite (subclasses of ValueError, as python-control does)."""


class ParameterError(ValueError):
    """A parameter set or a parameter value is invalid; the message names the field."""


class DesignError(ValueError):
    """An LMI design is infeasible or its certificate fails; the message names the inequality."""


class RankConditionError(DesignError):
    """No unknown input observer exists: rank(C D) < rank(D) (appendix B assumption)."""


class PeakVoltageError(DesignError):
    """The PDC design needs more than ``u_max`` on its certified box at this decay rate."""
