"""Figures (matplotlib, Agg backend). Import the submodules; the package core never imports this."""
