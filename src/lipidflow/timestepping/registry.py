"""A registry of named classes (the time schemes, the mesh motions): register, look up, list."""
from __future__ import annotations

__all__ = ["Registry"]


class Registry:
    """Classes by their ``name`` attribute; ``key`` is the config key they are chosen by (for messages)."""

    def __init__(self, key: str):
        self.key, self.classes = key, {}

    def register(self, cls: type) -> type:
        if not getattr(cls, "name", ""):
            raise ValueError(f"{self.key}: class {cls.__name__} has no name")
        self.classes[cls.name] = cls
        return cls

    def get(self, name: str):
        """An instance of the class registered as ``name``; KeyError naming the registered ones."""
        try:
            return self.classes[name]()
        except KeyError:
            raise KeyError(f"{self.key} must be one of {self.names()} (got {name!r})") from None

    def names(self) -> list[str]:
        return sorted(self.classes)
