"""The fail-safe rules around a law: stale, bad and hostile input, one commander per vessel."""

__all__ = []
