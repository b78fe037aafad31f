"""The operator's engine (section 2.3.2): commands, teaching at runtime, talk logs."""
