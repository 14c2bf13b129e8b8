"""HydraConfig, which the workspace asks for its run directory only when it was given none."""


class HydraConfig:
    @staticmethod
    def get():
        raise RuntimeError("hydra stand-in: no hydra run; pass the workspace an output_dir")
