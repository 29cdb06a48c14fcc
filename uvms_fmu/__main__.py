"""``python -m uvms_fmu``: the ``uvms`` command line (uvms_fmu.app.cli)."""

from uvms_fmu.app.cli import main

raise SystemExit(main())
