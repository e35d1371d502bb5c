"""``python -m flatnr cache``: where :mod:`flatnr.system.cache` keeps generated code and
how much, or clearing it."""

from .errors import CommandLineError

HELP = "show or clear the cache of generated code"
DESCRIPTION = ("Show where flatnr keeps generated code and derivations (FLATNR_CACHE), and "
               "how much, or clear it.")


def add_arguments(parser):
    """Add the ``cache`` command's options to ``parser`` (an argparse parser)."""
    parser.add_argument("--clear", action="store_true", help="remove everything in the cache")


def main(arguments):
    """Run the ``cache`` command on parsed ``arguments``; return the exit status."""
    from ..system import cache

    try:
        if arguments.clear:
            print(f"removed {cache.clear()} files from {cache.directory()}")
            return 0
        entries, size = cache.usage()
        limit = cache.size_limit()
    except OSError as error:
        raise CommandLineError(str(error)) from None
    print(f"{cache.directory()}: {entries} files, {size / 2**20:.1f} MiB "
          f"(bound {limit / 2**20:.0f} MiB, FLATNR_CACHE_SIZE)")
    return 0
