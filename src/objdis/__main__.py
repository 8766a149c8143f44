import sys

from objdis.cli.main import main

sys.exit(main())
