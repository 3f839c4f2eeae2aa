"""The cable robot's estimation: sensor faults and the state filter of its pose."""
