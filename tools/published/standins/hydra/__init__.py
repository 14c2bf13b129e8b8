from hydra import utils  # noqa: F401


def main(*args, **kwargs):
    """hydra.main as a decorator that leaves the function alone (only scripts' __main__ uses it)."""
    return lambda function: function
