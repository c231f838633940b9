"""``python -m drivetrain``: the same as the ``drivetrain`` console script."""

from drivetrain.cli import main

if __name__ == "__main__":
    main()
