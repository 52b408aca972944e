"""The shape every ``align-agent`` subcommand's parser starts from."""

from __future__ import annotations

CONFIG_HELP = "config file or built-in name"


def command(
    sub,
    name: str,
    func,
    help: str,
    description: str | None = None,
    config: str | None = CONFIG_HELP,
    config_required: bool = True,
):
    """A subparser ``name`` running ``func(args)``, with ``--config`` (help ``config``; None:
    no ``--config``).  Returns the parser for the command's own arguments."""
    p = sub.add_parser(name, help=help, description=description)
    if config is not None:
        p.add_argument("--config", required=config_required, help=config)
    p.set_defaults(func=func)
    return p
