"""Controllers of the brachiation robot (paper 001): nmpc, swing-rti, zero."""
