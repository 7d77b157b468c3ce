"""The disturbance FMU: piecewise-constant disturbance inputs d1, d2 (20)."""
