"""remapdp-convert: the published checkpoint layout, refusals naming the file and the key, weight
selection, plain state dicts, the bf16 rule.

    test_convert.py FIXTURE_DIR   (the folder make_io_fixtures.py filled)
"""
import contextlib
import io
import json
import os
import subprocess
import sys
import tempfile
import unittest

import dill
import numpy as np
import torch
from omegaconf import DictConfig, OmegaConf

import convert_checkpoint
from remapdp_reference.rmap import read_rmap, read_table

CONVERTER = convert_checkpoint.__file__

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

    def edited_payload(self, edit, name="edited.ckpt"):
        """small.ckpt with `edit` applied to its whole payload, saved as the training code saves it."""
        payload = torch.load(fixture("small.ckpt"), pickle_module=dill)
        edit(payload)
        path = self.path(name)
        torch.save(payload, path, pickle_module=dill)
        return path

    def edited_checkpoint(self, edit):
        return self.edited_payload(lambda payload: edit(payload["state_dicts"]["ema_model"]))

    def assert_same_file_as_the_fixture(self, path):
        meta, arrays = read_rmap(path)
        want_meta, want = read_rmap(fixture("small_f32.rmap"))
        self.assertEqual(meta["model"], want_meta["model"])
        self.assertEqual(sorted(arrays), sorted(want))
        for name in want:
            np.testing.assert_array_equal(arrays[name], want[name], err_msg=name)

    def assert_one_line_refusal(self, args, file, message):
        """Exit status 1, and stderr is one line naming `file` and holding `message`: no traceback."""
        status, _, err = run_converter(*args)
        self.assertEqual(status, 1, err)
        self.assertNotIn("Traceback", err)
        self.assertEqual(err.count("\n"), 1, err)
        self.assertTrue(err.startswith(f"remapdp-convert: error: {file}: "), err)
        self.assertIn(message, err)
        self.assertFalse(os.path.exists(self.path("out.rmap")))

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
        self.assert_refused(path, f"missing tensor '{name}' [256]")

    def test_refuses_a_missing_normaliser_naming_it(self):
        name = "normalizer.params_dict.action.offset"
        path = self.edited_checkpoint(lambda sd: sd.pop(name))
        self.assert_refused(path, f"missing tensor '{name}' (the normaliser of 'action')")

    def test_checkpoint_fixture_has_the_published_workspace_layout(self):
        payload = torch.load(fixture("small.ckpt"), pickle_module=dill)
        self.assertEqual(sorted(payload), ["cfg", "pickles", "state_dicts"])
        self.assertIsInstance(payload["cfg"], DictConfig)
        self.assertEqual(list(payload["state_dicts"]), ["model", "ema_model", "optimizer"])
        self.assertEqual(sorted(payload["pickles"]), ["_output_dir", "epoch", "global_step"])
        self.assertIsNone(dill.loads(payload["pickles"]["_output_dir"]))
        for name in ("model", "ema_model"):
            state = payload["state_dicts"][name]
            self.assertEqual(list(state)[0], "_dummy_variable", name)
            for dummy in ("_dummy_variable", "mask_generator._dummy_variable"):
                self.assertEqual(list(state[dummy].shape), [0], f"{name}: {dummy}")
            self.assertEqual(list(state["normalizer.params_dict.xy_plane.input_stats.max"]), [255, 255, 255])
        optimizer = payload["state_dicts"]["optimizer"]
        self.assertEqual(len(optimizer["state"]), len(optimizer["param_groups"][0]["params"]))
        self.assertIn("exp_avg_sq", optimizer["state"][0])
        cfg = payload["cfg"]
        self.assertTrue(cfg.training.use_ema)
        self.assertEqual(cfg.task.shape_meta, cfg.shape_meta)
        self.assertEqual(cfg.policy.obs_encoder.rgb_dim, 32)
        self.assertEqual(cfg.policy.n_action_steps, 8)  # ${eval:...} resolved, as train.py leaves it
        self.assertNotIn("fusion", cfg.policy.obs_encoder)  # hard-coded in the published SpatialEncoder

    def assert_converts_taking(self, checkpoint, taken, final_conv_npy):
        """`checkpoint` converts taking state_dicts[`taken`], whose model.final_conv.1.weight is that .npy."""
        status, out, err = run_converter(checkpoint, self.path("out.rmap"), "--rig", self.rig)
        self.assertEqual(status, 0, err)
        self.assertIn(f"weights        {taken},", out)
        metadata, arrays = read_rmap(self.path("out.rmap"))
        self.assertEqual(metadata["converter"]["weights"], taken)
        np.testing.assert_array_equal(arrays["model.final_conv.1.weight"], np.load(fixture(final_conv_npy)))
        return arrays

    def test_published_checkpoint_converts_to_the_ema_weights(self):
        arrays = self.assert_converts_taking(fixture("small.ckpt"), "ema_model", "expected/model.final_conv.1.weight.npy")
        self.assertNotIn("_dummy_variable", " ".join(arrays))
        self.assertFalse(np.array_equal(np.load(fixture("expected/model.final_conv.1.weight.npy")),
                                        np.load(fixture("training_final_conv.npy"))))

    def test_cfg_without_ema_takes_the_model_weights_of_the_same_checkpoint(self):
        def no_ema(payload):
            payload["cfg"].training.use_ema = False
        self.assert_converts_taking(self.edited_payload(no_ema), "model", "training_final_conv.npy")

    def test_cfg_as_a_plain_dict_converts_like_the_dictconfig(self):
        path = self.edited_payload(lambda p: p.__setitem__("cfg", OmegaConf.to_container(p["cfg"])))
        status, _, err = run_converter(path, self.path("out.rmap"), "--rig", self.rig)
        self.assertEqual(status, 0, err)
        self.assert_same_file_as_the_fixture(self.path("out.rmap"))

    def test_ignores_the_optimizer_state_and_the_pickles(self):
        def scramble(payload):
            payload["pickles"] = {"_output_dir": b"not dill bytes", "epoch": b"\x80\x04junk"}
            payload["state_dicts"]["optimizer"] = {"state": {0: {"exp_avg": torch.ones(7)}}, "param_groups": []}
        status, _, err = run_converter(self.edited_payload(scramble), self.path("out.rmap"), "--rig", self.rig)
        self.assertEqual(status, 0, err)
        self.assert_same_file_as_the_fixture(self.path("out.rmap"))

    def test_refuses_a_dummy_variable_that_holds_values(self):
        for name in ("_dummy_variable", "mask_generator._dummy_variable"):
            with self.subTest(name=name):
                path = self.edited_checkpoint(lambda sd: sd.__setitem__(name, torch.zeros(2)))
                self.assert_one_line_refusal([path, self.path("out.rmap"), "--rig", self.rig], path,
                                             f"tensor '{name}' [2] is not empty")

    def test_refuses_what_is_not_a_checkpoint_in_one_line(self):
        random_bytes, empty, json_file = self.path("random.ckpt"), self.path("empty.ckpt"), self.path("rig.ckpt")
        with open(random_bytes, "wb") as f:
            f.write(np.random.default_rng(0).integers(0, 256, 4096, dtype=np.uint8).tobytes())
        open(empty, "wb").close()
        with open(json_file, "w") as f:
            json.dump({"views": []}, f)
        for path, message in ((random_bytes, "not a PyTorch checkpoint"), (empty, "an empty file, not a checkpoint"),
                              (json_file, "a JSON file, not a checkpoint"),
                              (self.path("missing.ckpt"), "no such file")):
            with self.subTest(path=os.path.basename(path)):
                self.assert_one_line_refusal([path, self.path("out.rmap"), "--rig", self.rig], path, message)

    def test_refuses_a_checkpoint_without_cfg_or_state_dicts_in_one_line(self):
        for key, message in (("cfg", "the checkpoint holds no cfg; give the training cfg with --config"),
                             ("state_dicts", "a workspace checkpoint without 'state_dicts'")):
            with self.subTest(key=key):
                path = self.edited_payload(lambda payload: payload.pop(key), name=f"no_{key}.ckpt")
                self.assert_one_line_refusal([path, self.path("out.rmap"), "--rig", self.rig], path, message)

    def test_refuses_a_rig_whose_image_size_is_not_width_and_height_in_one_line(self):
        with open(self.rig) as f:
            rig = json.load(f)
        for size in (28, [28], [28, "28"], [28, 28, 3], [0, 28]):
            with self.subTest(size=size):
                path = self.path("rig.json")
                with open(path, "w") as f:
                    json.dump(dict(rig, image_size=size), f)
                self.assert_one_line_refusal([fixture("small.ckpt"), self.path("out.rmap"), "--rig", path], path,
                                             f"rig: image_size must be [width, height] in pixels, got {json.dumps(size)}")

    def test_help_and_a_missing_file_need_no_torch(self):
        fake = self.path("no_torch")
        os.makedirs(os.path.join(fake, "torch"))
        with open(os.path.join(fake, "torch", "__init__.py"), "w") as f:
            f.write("raise ImportError('torch made unimportable by the test')\n")
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([fake, os.environ.get("PYTHONPATH", "")]))

        def run(*args):
            return subprocess.run([sys.executable, CONVERTER, *args], env=env, capture_output=True, text=True)
        self.assertIn("torch made unimportable", run(fixture("small.ckpt"), self.path("out.rmap")).stderr)
        helped = run("--help")
        self.assertEqual(helped.returncode, 0, helped.stderr)
        self.assertIn("usage: remapdp-convert", helped.stdout)
        missing = self.path("missing.ckpt")
        refused = run(missing, self.path("out.rmap"))
        self.assertEqual(refused.returncode, 1)
        self.assertEqual(refused.stderr, f"remapdp-convert: error: {missing}: no such file\n")

    def test_progress_lines_go_to_a_terminal_and_nowhere_else(self):
        terminal, device = os.openpty()
        try:
            run = subprocess.run([sys.executable, CONVERTER, fixture("small.ckpt"), self.path("out.rmap"),
                                  "--rig", self.rig], stdout=subprocess.PIPE, stderr=device, text=True)
            os.set_blocking(terminal, False)
            shown = b""
            with contextlib.suppress(BlockingIOError):
                while chunk := os.read(terminal, 4096):
                    shown += chunk
        finally:
            os.close(device)
            os.close(terminal)
        self.assertEqual(run.returncode, 0)
        shown = shown.decode()
        self.assertIn(f"remapdp-convert: loading {fixture('small.ckpt')}\r\n", shown)
        self.assertIn("remapdp-convert: checking 375 tensors against the model the cfg describes", shown)
        self.assertIn("converting: 100% 375/375", shown)  # the bar over them
        self.assertIn(f"remapdp-convert: writing {self.path('out.rmap')} (f32)", shown)
        self.assertNotIn("remapdp-convert: loading", run.stdout)
        _, out, err = run_converter(fixture("small.ckpt"), self.path("again.rmap"), "--rig", self.rig)
        self.assertEqual(err, "")
        self.assertNotIn("remapdp-convert: loading", out)

    def test_refuses_a_rig_that_does_not_fit_the_checkpoint(self):
        # The default (published RoboTwin) rig renders 224x224; the small model reads 28x28.
        status, _, err = run_converter(fixture("small.ckpt"), self.path("out.rmap"))
        self.assertEqual(status, 1)
        self.assertIn("rig: image_size [224, 224] (width, height) differs from the checkpoint's 28x28", err)

    def test_takes_model_weights_when_the_cfg_has_no_ema(self):
        self.assert_converts_taking(fixture("small_noema.ckpt"), "model", "expected/model.final_conv.1.weight.npy")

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

    def test_pointmap_only_checkpoint_converts_with_heads_and_no_rgb_networks(self):
        """dp_pmp.yaml's encoder: no rgb key, each PointMap ViT's head read; the rgb model SpatialEncoder
        builds anyway and the rgb planes' normalisers are skipped."""
        status, out, err = run_converter(fixture("small_pmp.ckpt"), self.path("out.rmap"), "--rig", self.rig)
        self.assertEqual(status, 0, err)
        self.assertIn("the shared rgb model", out)
        metadata, arrays = read_rmap(self.path("out.rmap"))
        model = metadata["model"]
        self.assertEqual(model["rgb_keys"], [])
        self.assertNotIn("dino", model)
        self.assertNotIn("fusion", model)
        self.assertEqual(model["pointmap_vit"]["out_dim"], 256)
        self.assertEqual(model["unet"]["global_cond_dim"], 2 * (3 * 256 + 28))
        self.assertEqual(sorted(model["normalizer"]), ["action", "agent_pos", "pmp_xy_plane", "pmp_xz_plane",
                                                       "pmp_yz_plane"])
        expected = os.path.join(fixture("pointmap_only"), "expected")
        self.assertEqual(sorted(arrays), sorted(name[:-len(".npy")] for name in os.listdir(expected)))
        self.assertIn("obs_encoder.key_model_map.pmp_xy_plane.head.weight", arrays)
        for name, value in arrays.items():
            np.testing.assert_array_equal(value, np.load(os.path.join(expected, name + ".npy")), err_msg=name)

    def test_summary_names_what_was_skipped_and_shared(self):
        status, out, err = run_converter(fixture("small.ckpt"), self.path("out.rmap"), "--rig", self.rig)
        self.assertEqual(status, 0, err)
        self.assertIn("375 (3.4 M parameters), 303 stored", out)
        self.assertIn("skipped        21 unused published tensors", out)


def dotted_paths(tree, prefix=""):
    """Every key path of a nested cfg, as 'a.b.c'."""
    paths = set()
    for key, value in tree.items():
        path = prefix + str(key)
        paths.add(path)
        if isinstance(value, dict):
            paths |= dotted_paths(value, path + ".")
    return paths


class PublishedLayoutTest(unittest.TestCase):
    """The builder's checkpoints against what the published training workspace itself wrote
    (tests/data/published/small/checkpoint_layout.json, made by tools/published/)."""

    # Sizes the published run set for its small model (absent from the published cfg files).
    SIZE_PATHS = ("policy.obs_encoder.rgb_model.", "policy.obs_encoder.pointmap_cfg.", "policy.obs_encoder.rgb_dim")

    @classmethod
    def setUpClass(cls):
        with open(os.path.join(os.environ["REMAPDP_SOURCE_DIR"], "tests/data/published/small/checkpoint_layout.json")) as f:
            cls.published = json.load(f)
        cls.ours = torch.load(fixture("small.ckpt"), pickle_module=dill)

    def test_payload_and_pickles_have_the_published_entries(self):
        self.assertEqual(sorted(self.ours), self.published["payload"])
        self.assertEqual(sorted(self.ours["pickles"]), self.published["pickles"])
        self.assertEqual(sorted(self.ours["state_dicts"]), sorted(self.published["state_dicts"]))

    def test_state_dicts_hold_the_published_tensor_names(self):
        for name in ("model", "ema_model"):
            self.assertEqual(sorted(self.ours["state_dicts"][name]), sorted(self.published["state_dicts"][name]), name)

    def test_cfg_has_the_published_keys(self):
        def comparable(paths):
            return {p for p in paths if not p.startswith(self.SIZE_PATHS)}
        ours = dotted_paths(OmegaConf.to_container(self.ours["cfg"]))
        self.assertEqual(comparable(ours), comparable(dotted_paths(self.published["cfg"])))


if __name__ == "__main__":
    FIXTURES = sys.argv.pop(1)
    unittest.main()
