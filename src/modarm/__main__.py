import sys

from modarm.cli import main

sys.exit(main())
