"""Travelling waves: Newton's method in the moving frame, continuation, Bloch spectra."""
