"""Pure solver of continuous thick-muscle wrapping in the plane (no ROS imports)."""
