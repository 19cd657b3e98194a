# MAVLink 2 signing: every frame sent is signed; unsigned or wrongly signed frames are dropped.
# Make a key with `tmdc-console hil keygen ~/.config/tmdc-console/mavlink.key` and give the same
# key to the flight controller (set through your ground station; MAVProxy:
# `signing setup <passphrase>` hashes a passphrase with SHA-256, which this file also accepts).
name: signing_example
description: UDP 14540 with MAVLink 2 signing
url: udpin:127.0.0.1:14540
signing:
  key: ~/.config/tmdc-console/mavlink.key   # 32 raw bytes, 64 hex digits, or a passphrase
  link_id: 1
  allow_unsigned: []                        # e.g. [RADIO_STATUS] for an unsigned radio
