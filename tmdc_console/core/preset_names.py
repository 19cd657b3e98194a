"""The controller presets' names, importable without the controller (numpy, pydantic): the command
line lists them in its options before anything heavy is imported. ``controller.PRESETS`` is
checked against this tuple when it is built."""

PRESET_NAMES: tuple[str, ...] = ("tmdc", "tmaf-gt", "da", "mi", "px4-hte")
