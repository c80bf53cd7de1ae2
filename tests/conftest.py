"""Every process of the project speaks MAVLink 2; pymavlink picks its framing when it is first
imported, so the test process sets it before any test module imports pymavlink."""

import os

os.environ.setdefault("MAVLINK20", "1")
