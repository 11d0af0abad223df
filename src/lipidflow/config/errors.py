"""The one error of the config layer."""

__all__ = ["ConfigError"]


class ConfigError(ValueError):
    """A bad configuration: the message is one line naming the key (or file) and what is allowed."""
