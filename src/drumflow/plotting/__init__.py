"""Figures: one function per figure, each takes ``ax=None`` (or axes) and returns the figure."""
