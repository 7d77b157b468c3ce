"""The PI-FC FMU: PI-fuzzy controller with reference filter (Fig. 4), used as C-1 and C-2."""
