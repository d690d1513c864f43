"""``python -m cppr_fab``: the command line, with SIGINT and SIGTERM handled from its first line.

The handlers go in before the command line's module is imported, so a signal while Python imports
it ends the process as one during a command does (one line, exit 130 or 143, no traceback).
"""

from cppr_fab.app import signals


def main() -> None:
    """The ``cppr-fab`` executable (:func:`cppr_fab.app.cli.run`)."""
    try:
        signals.install()
        from cppr_fab.app.cli import run
    except BaseException as e:
        signals.leave(signals.ended_early(e))
    run()


if __name__ == "__main__":
    main()
