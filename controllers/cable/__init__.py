"""Controllers of the cable robot (paper 000): iol-lmpc, iol-pd, ctc-tdqp, hold."""
