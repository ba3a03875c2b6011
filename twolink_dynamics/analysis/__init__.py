"""Offline analysis of recordings: bag comparison, differentiation, residuals, identification."""
