# A flight controller's companion port (PX4 TELEM2 / USB) at 921600 baud. A 921600-8N1 UART
# carries ~92 kB/s: 100 Hz set points (~51 B) + 350 state messages/s (~40 B) use ~20 %.
name: serial
description: companion serial port /dev/ttyACM0 at 921600 baud
url: /dev/ttyACM0
baud: 921600
