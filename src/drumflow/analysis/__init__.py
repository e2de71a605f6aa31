"""Analyses of the drum model: steady branch, hysteresis, slowing down, statistics."""
