"""Robot adapters and analytic models, one pair per robot."""
