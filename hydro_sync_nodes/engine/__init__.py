"""Offline engine: owns time, integration and logging of a scenario in one process."""
