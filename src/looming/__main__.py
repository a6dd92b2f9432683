import sys

from looming._cli.main import main

sys.exit(main())
