"""The control laws: controller O of (22)-(23) and the linearizing baseline L of (31)."""

__all__ = []
