"""The base process of ``heyrobot bench ros2``, run as ``python -m`` in a process of its own.

A module of its own: the package imports :mod:`heyrobot.robots.ros2._bench`, and running an
imported module with ``-m`` makes Python warn that it is found in ``sys.modules``.
"""

from __future__ import annotations

import sys

from heyrobot.robots.ros2._bench import base_main

if __name__ == "__main__":
    sys.exit(base_main(sys.argv[1:]))
