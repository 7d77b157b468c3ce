"""The pedestrians FMU of the Intelligent Space: people walking piecewise-linear paths."""
