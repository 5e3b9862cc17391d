import sys

from picker_tools.ros2cli.cli import main

sys.exit(main())
