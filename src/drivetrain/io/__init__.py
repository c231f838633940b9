"""Input and output: atomic file writes, output folders that never lose a file, measurements."""

from drivetrain.io.atomic import atomic_output_dir, atomic_write_bytes, atomic_write_text

__all__ = ["atomic_output_dir", "atomic_write_bytes", "atomic_write_text"]
