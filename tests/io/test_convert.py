"""remapdp-convert: refusals naming the key, weight selection, plain state dicts, the bf16 rule.

    test_convert.py FIXTURE_DIR   (the folder make_io_fixtures.py filled)
"""
import contextlib
import io
import os
import sys
import tempfile
import unittest

import dill
import numpy as np
import torch

import convert_checkpoint
from remapdp_reference.rmap import read_rmap, read_table

FIXTURES = None


def fixture(name):
    return os.path.join(FIXTURES, name)


def run_converter(*args):
    """(exit status, stdout, stderr) of remapdp-convert with `args`."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        status = convert_checkpoint.main([str(a) for a in args])
    return status, out.getvalue(), err.getvalue()


class ConverterTest(unittest.TestCase):
    def setUp(self):
        self.tmp = tempfile.TemporaryDirectory()
        self.rig = fixture("rig_small.json")

    def tearDown(self):
        self.tmp.cleanup()

    def path(self, name):
        return os.path.join(self.tmp.name, name)

    def edited_checkpoint(self, edit):
        payload = torch.load(fixture("small.ckpt"), pickle_module=dill)
        edit(payload["state_dicts"]["ema_model"])
        path = self.path("edited.ckpt")
        torch.save(payload, path, pickle_module=dill)
        return path

    def assert_refused(self, checkpoint, message, *extra):
        status, _, err = run_converter(checkpoint, self.path("out.rmap"), "--rig", self.rig, *extra)
        self.assertEqual(status, 1, err)
        self.assertIn(message, err)
        self.assertFalse(os.path.exists(self.path("out.rmap")))

    def test_refuses_an_unknown_tensor_naming_it(self):
        name = "obs_encoder.key_model_map.xy_plane.backbone.blocks.0.attn.extra"
        path = self.edited_checkpoint(lambda sd: sd.__setitem__(name, torch.zeros(3)))
        self.assert_refused(path, f"unknown tensor '{name}' [3]")

    def test_refuses_a_mis_shaped_tensor_naming_it(self):
        name = "model.mid_modules.0.blocks.0.block.0.weight"
        path = self.edited_checkpoint(lambda sd: sd.__setitem__(name, sd[name][:, :, :3].clone()))
        self.assert_refused(path, f"tensor '{name}' has shape [64, 64, 3], the cfg implies [64, 64, 5]")

    def test_refuses_a_missing_tensor_naming_it(self):
        name = "obs_encoder.fusion_transformer.layers.1.norm2.bias"
        path = self.edited_checkpoint(lambda sd: sd.pop(name))
        self.assert_refused(path, f"missing tensor '{name}' [24]")

    def test_refuses_a_missing_normaliser_naming_it(self):
        name = "normalizer.params_dict.action.offset"
        path = self.edited_checkpoint(lambda sd: sd.pop(name))
        self.assert_refused(path, f"missing tensor '{name}' (the normaliser of 'action')")

    def test_refuses_a_rig_that_does_not_fit_the_checkpoint(self):
        # The default (published RoboTwin) rig renders 224x224; the small model reads 28x28.
        status, _, err = run_converter(fixture("small.ckpt"), self.path("out.rmap"))
        self.assertEqual(status, 1)
        self.assertIn("rig: image_size [224, 224] (width, height) differs from the checkpoint's 28x28", err)

    def test_takes_model_weights_when_the_cfg_has_no_ema(self):
        status, out, err = run_converter(fixture("small_noema.ckpt"), self.path("out.rmap"), "--rig", self.rig)
        self.assertEqual(status, 0, err)
        self.assertIn("weights        model,", out)
        metadata, arrays = read_rmap(self.path("out.rmap"))
        self.assertEqual(metadata["converter"]["weights"], "model")
        np.testing.assert_array_equal(arrays["model.final_conv.1.weight"],
                                      np.load(fixture("expected/model.final_conv.1.weight.npy")))

    def test_plain_state_dict_needs_the_training_cfg(self):
        status, _, err = run_converter(fixture("small_state_dict.pt"), self.path("out.rmap"), "--rig", self.rig)
        self.assertEqual(status, 1)
        self.assertIn("a plain state dict carries no cfg; give the training cfg with --config", err)

    def test_plain_state_dict_with_its_cfg_converts_like_the_checkpoint(self):
        status, _, err = run_converter(fixture("small_state_dict.pt"), self.path("out.rmap"), "--rig", self.rig,
                                       "--config", fixture("small_cfg.yaml"))
        self.assertEqual(status, 0, err)
        plain_meta, plain = read_rmap(self.path("out.rmap"))
        ckpt_meta, ckpt = read_rmap(fixture("small_f32.rmap"))
        self.assertEqual(plain_meta["model"], ckpt_meta["model"])
        self.assertEqual(sorted(plain), sorted(ckpt))
        for name in ckpt:
            np.testing.assert_array_equal(plain[name], ckpt[name], err_msg=name)

    def test_bf16_narrows_exactly_the_linear_and_conv_weights(self):
        _, entries, _, _ = read_table(fixture("small_bf16.rmap"))
        for e in entries:
            matrix = len(e["shape"]) >= 2 and e["name"].endswith("weight")
            self.assertEqual(e["dtype"], "bf16" if matrix else "f32", e["name"])
        names = {e["name"]: e["dtype"] for e in entries}
        self.assertEqual(names["obs_encoder.fusion_transformer.layers.0.self_attn.in_proj_weight"], "bf16")
        self.assertEqual(names["model.up_modules.0.2.conv.weight"], "bf16")
        self.assertEqual(names["obs_encoder.key_model_map.xy_plane.backbone.pos_embed"], "f32")
        self.assertEqual(names["obs_encoder.key_model_map.xy_plane.backbone.blocks.0.ls1.gamma"], "f32")

    def test_summary_names_what_was_skipped_and_shared(self):
        status, out, err = run_converter(fixture("small.ckpt"), self.path("out.rmap"), "--rig", self.rig)
        self.assertEqual(status, 0, err)
        self.assertIn("375 (0.6 M parameters), 303 stored", out)
        self.assertIn("skipped        21 unused published tensors", out)
        self.assertIn("converting", err)  # tqdm progress


if __name__ == "__main__":
    FIXTURES = sys.argv.pop(1)
    unittest.main()
