"""heyrobot."""
