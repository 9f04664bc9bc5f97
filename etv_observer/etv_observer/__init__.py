"""Nonlinear Unknown Input Observer (NUIO) for the T-S fuzzy throttle model."""
