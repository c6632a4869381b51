"""Gymnasium environment classes."""
