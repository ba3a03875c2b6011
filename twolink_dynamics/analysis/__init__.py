"""Offline analysis of recordings: differentiation, model residuals, parameter identification."""
