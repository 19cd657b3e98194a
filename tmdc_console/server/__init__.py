"""The web console: a FastAPI server hosting the live session, the viser UI and the REST API."""
