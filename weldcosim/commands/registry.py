"""The one way a subcommand is registered: a :class:`Command`, a line of :data:`weldcosim.commands.COMMANDS`.

A command names its module in this package; the module defines ``add_<name>_arguments(parser)``
and ``cmd_<name>(args) -> int`` (``-`` in the name as ``_``).  The module is imported only when
the command is parsed or its help is shown (:class:`CommandParser`), so ``weldcosim --version``
and ``weldcosim --help`` import none of the commands.
"""
from __future__ import annotations

import argparse
import importlib
from dataclasses import dataclass
from types import ModuleType
from typing import Any, Callable, Sequence

__all__ = ["Command", "Parser", "CommandParser", "add_command"]


class Parser(argparse.ArgumentParser):
    """An argument parser that takes no abbreviated options (``--fmu`` is never ``--fmu-dir``).

    Its subparsers are of the same class, so every subcommand refuses abbreviations too.
    """

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        kwargs["allow_abbrev"] = False
        super().__init__(*args, **kwargs)


@dataclass(frozen=True)
class Command:
    """A subcommand of ``weldcosim``.

    Parameters
    ----------
    name : str
        ``weldcosim NAME``.
    help : str
        Its line in ``weldcosim --help``.
    module : str
        Its module in :mod:`weldcosim.commands`.
    description : str
        The paragraph of ``weldcosim NAME --help``.
    epilog : str, optional
        Printed after its options.
    """

    name: str
    help: str
    module: str
    description: str
    epilog: str | None = None

    def load(self) -> ModuleType:
        """The command's module, imported.

        Returns
        -------
        module
        """
        return importlib.import_module(f"{__package__}.{self.module}")

    @property
    def add_arguments(self) -> Callable[[argparse.ArgumentParser], None]:
        """``add_<name>_arguments`` of its module.

        Returns
        -------
        callable(ArgumentParser)
            Adds the command's arguments to a parser.
        """
        return getattr(self.load(), f"add_{self.name.replace('-', '_')}_arguments")

    @property
    def run(self) -> Callable[[argparse.Namespace], int]:
        """``cmd_<name>`` of its module.

        Returns
        -------
        callable(Namespace) -> int
            Runs the command and returns the exit status (or raises ScenarioError, MasterError, ...
            that :func:`weldcosim.cli.main` prints with status 2).
        """
        return getattr(self.load(), f"cmd_{self.name.replace('-', '_')}")


class CommandParser(Parser):
    """A subcommand's parser, its arguments added from its module when first needed.

    Parameters
    ----------
    command : Command
    *args, **kwargs
        As for :class:`argparse.ArgumentParser`.
    """

    def __init__(self, *args: Any, command: Command, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.command, self.loaded = command, False

    def load(self) -> "CommandParser":
        """Add the command's arguments (once).

        Returns
        -------
        CommandParser
            Itself.
        """
        if not self.loaded:
            self.loaded = True
            self.command.add_arguments(self)
            self.set_defaults(func=self.command.run)
        return self

    def parse_known_args(self, args: Sequence[str] | None = None,        # type: ignore[override]
                         namespace: Any = None) -> Any:
        """As :meth:`argparse.ArgumentParser.parse_known_args`, the arguments added first.

        Parameters
        ----------
        args : sequence of str, optional
        namespace : argparse.Namespace, optional

        Returns
        -------
        (Namespace, list of str)
        """
        return super(CommandParser, self.load()).parse_known_args(args, namespace)

    def format_help(self) -> str:
        """As :meth:`argparse.ArgumentParser.format_help`, the arguments added first.

        Returns
        -------
        str
        """
        return super(CommandParser, self.load()).format_help()

    def format_usage(self) -> str:
        """As :meth:`argparse.ArgumentParser.format_usage`, the arguments added first.

        Returns
        -------
        str
        """
        return super(CommandParser, self.load()).format_usage()


def add_command(sub: "argparse._SubParsersAction", command: Command, load: bool = False) -> CommandParser:
    """Add ``command`` to the subparsers ``sub``.

    Parameters
    ----------
    sub : argparse._SubParsersAction
        The subparsers of the main parser (``parser_class=CommandParser``).
    command : Command
    load : bool
        Add its arguments now (else when it is parsed or its help shown).

    Returns
    -------
    CommandParser
    """
    p = sub.add_parser(command.name, help=command.help, description=command.description, epilog=command.epilog,
                       command=command)
    return p.load() if load else p
