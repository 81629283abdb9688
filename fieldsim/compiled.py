"""Whether the compiled kernels run (:mod:`fieldsim.body_kernel`, :mod:`fieldsim.servo_kernel`).

``ERS7_COMPILED=0`` in the environment runs the interpreted models instead -- the same
arithmetic, bit for bit (the tests compare them), without importing numba: for a machine where
numba cannot be installed, or an emulated one where importing it and loading its cache takes
minutes (the vcan suite's VM).  Read once, at import.
"""

from __future__ import annotations

import os

#: The compiled kernels are used (the default); ``ERS7_COMPILED=0`` turns them off.
ENABLED = os.environ.get("ERS7_COMPILED", "1").strip() not in ("0", "no", "false", "off")
