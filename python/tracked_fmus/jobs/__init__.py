"""The jobs behind the console command `tracked-fmus`: the main job (`main`),
the many-seed studies (`study` and the modules it runs), the reference
results (`reference_results`) and the Python-side benchmark (`bench`)."""


def one_of(names, what: str):
    """An argparse `type` that accepts a name of `names` only: a list of
    names on the command line defaults to none given (the caller then takes
    all), where argparse's `choices` would check a list default as one
    value."""
    import argparse

    def check(name: str) -> str:
        if name not in names:
            raise argparse.ArgumentTypeError(f"no {what} {name!r}; choose from {', '.join(names)}")
        return name

    return check
