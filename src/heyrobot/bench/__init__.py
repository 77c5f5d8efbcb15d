"""Benchmarks behind ``heyrobot bench``: each module offers ``add_arguments`` and ``run``."""
