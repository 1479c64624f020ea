"""The exceptions probeact raises. Each carries the Rust error's message whole."""


class ProbeActError(Exception):
    """Base of every error the Rust side raises."""


class InputError(ProbeActError, ValueError):
    """Bad input to a step or a component: a wrong length or shape, NaN or infinity, a value out of range,
    arguments that do not go together, a hidden state the probe cannot read."""


class ConfigError(ProbeActError, ValueError):
    """An intervention config that does not load: TOML syntax, an unknown key, a value out of range."""


class ProbeFileError(ProbeActError, ValueError):
    """A probe file that does not load: not a probe file, another version, a tensor of the wrong shape."""


class MissingFileError(ProbeActError, FileNotFoundError):
    """A probe or config file that does not exist."""
