import sys

from hdhils.cli import main

sys.exit(main())
