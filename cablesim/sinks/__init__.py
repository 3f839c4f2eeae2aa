"""Sinks: called on every controller tick (trace, rerun stream, video, progress)."""
