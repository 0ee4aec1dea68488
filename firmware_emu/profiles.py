"""Client profiles: base settings that match what each rFLEX client's stock set-up expects.

A real Magellan's constants, brake and failsafe are whatever the robot was built with; a client
is configured to match. Pointed at the emulator with its stock configuration, each client
expects something slightly different (facts from the rFLEX spec, sections 5-8): Player's
``magellan.cfg`` has its own units and never releases the brake unasked; ROS's driver relies
on the watchdog to stop; CARMEN releases the brake itself. A profile sets the emulated base
the way that client's stock configuration assumes, and says what to set in the client
instead when the base keeps the Magellan Pro's own values (``hivemind``, the default).
``hil base serve --profile NAME`` applies one; any explicit option overrides it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from firmware_emu.codec import OutputMode


@dataclass(frozen=True)
class ClientProfile:
    name: str
    client: str
    settings: dict[str, Any]  # BaseConfig fields that differ from the Magellan Pro defaults
    configure: tuple[str, ...]  # what to set in the client against the default base
    start_up: str  # what the client does at start-up, and what the profile does about it


PROFILES: dict[str, ClientProfile] = {p.name: p for p in (
    ClientProfile(
        "hivemind", "HIVEMind's own driver (hivemind.drivers.rflex_base)", {},
        ("nothing: it uses the Magellan Pro's constants (31271.8 units/m, 4752.6 units/rad, "
         "1475 sonar units/m)",),
        "releases the brake after set-defaults; resends a non-zero velocity every 0.1 s, so the "
        "1 s watchdog stops it only when it is gone"),
    ClientProfile(
        "player", "Player's rflex driver with its stock config/magellan.cfg",
        {"trans_units_per_m": 31387.0, "rot_units_per_rad": 4654.2, "sonar_units_per_m": 1474.0,
         "brake_at_power_on": False, "watchdog_s": None, "bumper_style": "addr"},
        ("odo_distance_conversion 31271.8, "
         "odo_angle_conversion 4752.6, range_distance_conversion 1.475 (raw units a mm; the "
         "stock file has 31387, 4654.2 and 1.474)",
         "rflex_bumper_style \"bit\" (the option the driver reads; unset, or any other "
         "value, it takes addr, and the stock file leaves it unset)",
         "rflex_serial_port = the RUN/robotN.tty link (the only port option the driver reads; "
         "unset, it opens its own default, /dev/ttyR0; the stock file names /dev/ttyUSB0)",
         "rflex_power_offset left at 0, the driver's default (a B21 set-up adds 1.2 V)"),
        "releases the brake only on a motor-power request, so on an engaged brake its first "
        "command moves 0 m: the profile powers on released; it sends motion only when a new "
        "command comes in, so a 1 s watchdog stops a cruise: the profile has none"),
    ClientProfile(
        "ros", "ROS rwi_ros rflex driver", {"output_mode": OutputMode.STUFF},
        ("a Magellan header beside its b21_config.h and atrvjr_config.h, compiled in its "
         "place (the driver's constants are #defines, not ROS parameters), with:",
         "ODO_DISTANCE_CONVERSION 31271.8 and ODO_ANGLE_CONVERSION 4752.6 (its shipped robots' "
         "constants are a B21's, 103000 and 35000)",
         "the sonar layout: SONARS_PER_BANK {8, 8}, SONAR_RING_BANK_BOUND {0, 2, 2} and "
         "SONARS_PER_RING {16, 0} (it reads ring r from banks SONAR_RING_BANK_BOUND[r] up to "
         "[r + 1], SONARS_PER_BANK[b] sonars of bank b from id 16 b (SONAR_MAX_PER_BANK "
         "16): the B21's 4 a bank reads ids 0-3 and 16-19 and loses 4-7 and 20-23, 8 of the "
         "Magellan's 16), and for ring 0 SONAR_RING_START_ANGLE 247.5, SONAR_RING_ANGLE_INC "
         "-22.5 and SONAR_RING_DIAMETER 0.2 (it draws sonar i at START + INC i degrees, the "
         "range plus DIAMETER out, a radius: the Magellan's ring of 200 mm; the B21's is 24 "
         "sonars 15 degrees apart from 180)",
         "POWER_OFFSET 0 (it adds POWER_OFFSET to the voltage the base reports: the B21's "
         "1.2 reads 26.0 V as 27.2 V) and PLUGGED_THRESHOLD above the battery's own voltage "
         "(it says plugged in above it; the B21's 25.0 V calls a 26.0 V base plugged in)",
         "its port parameter (port, default /dev/ttyUSB0) = the RUN/robotN.tty link"),
        "sends motion at 10 Hz while moving and nothing once stopped, relying on the watchdog "
        "(kept at 1 s); starts assuming the brake is on and releases it from its "
        "reconfigure setting; its reader handles 1B 00 stuffing, as the real base sends it"),
    ClientProfile(
        "carmen", "CARMEN's rflex library (Magellan Pro model)",
        {"output_mode": OutputMode.RAW},
        ("nothing: CARMEN's model table is where the Magellan Pro's constants come from",),
        "releases the brake at init; counts bytes to find a frame's end (raw 0x1B is fine, "
        "stuffed frames are lost)"),
)}
