"""Gaussian Process Implicit Surfaces (thesis Chapter 3, Appendix A). numpy/scipy only."""
