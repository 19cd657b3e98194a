# A TCP client link, e.g. to a SITL or a router's TCP server port.
name: tcp
description: TCP client to 127.0.0.1:5760
url: tcp:127.0.0.1:5760
