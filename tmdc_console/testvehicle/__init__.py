"""A PX4-style flight controller on a MAVLink link: the test vehicle (the console's SITL peer).

It is the other end of the console's link (:mod:`tmdc_console.hil`), for tests and demos that
need no hardware: ``python -m tmdc_console.testvehicle --link URL [--mode sim|hil]`` or
``tmdc-console hil vehicle``. The console never imports it; it uses the console's MAVLink
plumbing (:mod:`tmdc_console.hil.link`, ``.frames``, ``.peer``, ``.px4``, ``.sensors``).

- :mod:`.vehicle` -- :class:`~.vehicle.TestVehicle`: the MAVLink side (telemetry, commands,
  parameters, set points, HIL, test hooks);
- :mod:`.backends` -- what flies: its own PyBullet vehicle (``sim``) or the console's HIL
  sensor stream (``hil``);
- :mod:`.commander`, :mod:`.navigator`, :mod:`.params` -- PX4's rules it follows;
- :mod:`.messages` -- the status messages it sends;
- :mod:`.cli` -- its command line.
"""
