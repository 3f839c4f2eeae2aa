"""What the controllers of both robots use: the QP seam and its backends, the solver guard."""
