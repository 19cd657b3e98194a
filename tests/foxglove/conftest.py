"""The HIL tests' real peers (the test-vehicle process), for ``hil fly --foxglove``."""

from tests.hil.conftest import procs  # noqa: F401 - a fixture, used by name
