# Against the project's test vehicle (tmdc-console hil vehicle --link udpin:127.0.0.1:14580):
# the console sends to it; the push hook is allowed because the peer is a simulation.
name: udp_test_vehicle
description: console -> test vehicle on UDP 14580, push hook on
url: udpout:127.0.0.1:14580
test_hooks: true
