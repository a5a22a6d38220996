"""``python -m aeroharvest``: the command line."""

from aeroharvest.cli import main

if __name__ == "__main__":
    main()
