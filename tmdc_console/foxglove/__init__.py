"""The live flight over the Foxglove WebSocket protocol: the recorder's topics, schemas and
stamps, streamed as they are written (see ``docs/foxglove.md``). Read-only; behind the
console's own Host, Origin and token rules."""
