import sys

from .common import single_thread_env

single_thread_env()

from .run import main  # noqa: E402

sys.exit(main())
