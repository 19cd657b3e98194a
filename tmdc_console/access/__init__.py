"""Who may talk to the console, below everything that serves it: the Host, local-user, token
and Origin rules (:mod:`.rules`), the tickets and signed links a browser carries
(:mod:`.credentials`) and the kernel's word on a loopback peer's user (:mod:`.peer`).

The web server's request guard (:mod:`tmdc_console.server.guard`) and the Foxglove stream's
handshake (:mod:`tmdc_console.foxglove.handshake`) apply the same rules from here, so neither
imports the other's floor (the stream is also served by ``tmdc-console hil fly``, which knows
no web server)."""
