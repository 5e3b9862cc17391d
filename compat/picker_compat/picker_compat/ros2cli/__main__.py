import sys

from picker_compat.ros2cli.cli import main

sys.exit(main())
