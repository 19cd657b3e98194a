"""The browser UI, built with viser from Python: the 3D scene and the GUI panels."""
