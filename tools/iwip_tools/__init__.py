"""Host-side tools for the IWIP HOSM firmware: figures, and (later) CAN tools."""
