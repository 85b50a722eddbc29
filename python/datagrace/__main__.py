"""``python -m datagrace …`` and the ``datagrace`` command: the same CLI as the binary, in
this process, with its exit codes."""

import sys

from ._native import cli


def main() -> None:
    sys.exit(cli(["datagrace", *sys.argv[1:]]))


if __name__ == "__main__":
    main()
