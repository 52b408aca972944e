"""align-agent: passive-aligning push control for fully-actuated aerial vehicles."""

__version__ = "0.1.0"
