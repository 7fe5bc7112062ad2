"""Session files: MCAP with JSON channels; writer, reader, salvage of a crashed file."""
