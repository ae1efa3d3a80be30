"""Controllers that command the plant: the driver model (Ch.1 §5) and the reference ECU model
for SILS (Ch.1 §7). They read signals and return commands; they never reach into the plant."""
