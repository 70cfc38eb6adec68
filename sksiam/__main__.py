"""``python -m sksiam``: the ``sksiam`` console command."""

if __name__ == "__main__":
    from .cli import console

    console()
