"""C models of the robot's parts that the firmware backends hook in (hil/parts/*.c), and
their cffi test builds (hil.parts.build)."""
