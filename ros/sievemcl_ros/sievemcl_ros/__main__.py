"""``python -m sievemcl_ros [--ros-args ...]``: the ``sievemcl-ros`` command."""

from sievemcl_ros import main

raise SystemExit(main())
