"""Hardware-in-the-loop: everything that stands in for the world around the firmware."""
