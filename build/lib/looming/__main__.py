import sys

from looming._cli import main

sys.exit(main())
