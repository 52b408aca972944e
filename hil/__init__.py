"""Software-in-the-loop harness: the plant, a fake flight controller and a fake foot MCU."""
