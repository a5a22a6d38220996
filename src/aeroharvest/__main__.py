"""``python -m aeroharvest``: the command line."""

from aeroharvest._entry import main

if __name__ == "__main__":
    main()
