"""The planner FMU: potential-field reference trajectory and the outer position loop (3)-(6)."""
