"""What the controllers of both robots use: the QP layer (``qp/``), condensing, the solver guard."""
