"""Domain errors of the suite (subclasses of ValueError, as python-control does)."""


class ParameterError(ValueError):
    """A parameter set or a parameter value is invalid; the message names the field."""
