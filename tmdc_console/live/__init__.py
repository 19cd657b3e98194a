"""The live session: one flight -- simulated, or a vehicle on a MAVLink link -- and everything
the console does to it, with no web framework in it. ``server/`` puts it on HTTP, ``ui/`` on
viser; both import this package, never the other way round."""
