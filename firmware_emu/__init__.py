"""Emulated RWI Magellan base controller speaking the rFLEX serial protocol.

The core is sans-IO (bytes in, bytes out, events); only ``firmware_emu.pty_host``
touches file descriptors.
"""
