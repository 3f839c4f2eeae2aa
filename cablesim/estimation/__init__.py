"""What a real robot measures and infers: sensor faults and state filters (robot-agnostic)."""
