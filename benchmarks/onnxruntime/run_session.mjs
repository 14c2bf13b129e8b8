// Runs one ONNX model in ONNX Runtime (CPU) as benchmarks/compare_peers.py times its peer:
//   node run_session.mjs MODEL.onnx IN_DIR OUT_DIR THREADS WARM_CALLS
// IN_DIR holds NAME.npy for each model input; each output is written to OUT_DIR/NAME.npy.
// Prints one JSON line: load_ms, cold_ms (the first call after loading), warm_ms (best of
// WARM_CALLS further calls) and max_rss_mb (the process's peak resident set).
import { readFileSync, writeFileSync } from "node:fs";
import { join } from "node:path";
import { performance } from "node:perf_hooks";
import ort from "onnxruntime-node";

// .npy dtypes this driver reads and writes: numpy descr -> (ONNX Runtime type, typed array).
const DTYPES = {
  "<f4": ["float32", Float32Array],
  "<i8": ["int64", BigInt64Array],
};

function readNpy(path) {
  const bytes = readFileSync(path);
  const major = bytes[6];
  const headerLength = major === 1 ? bytes.readUInt16LE(8) : bytes.readUInt32LE(8);
  const start = (major === 1 ? 10 : 12) + headerLength;
  const header = bytes.subarray(major === 1 ? 10 : 12, start).toString("latin1");
  const descr = header.match(/'descr':\s*'([^']+)'/)[1];
  if (!(descr in DTYPES) || /'fortran_order':\s*True/.test(header)) {
    throw new Error(`${path}: expected a C-ordered float32 or int64 array, got ${header.trim()}`);
  }
  const dims = header.match(/'shape':\s*\(([^)]*)\)/)[1].split(",").filter((s) => s.trim()).map(Number);
  const [type, Typed] = DTYPES[descr];
  const data = bytes.buffer.slice(bytes.byteOffset + start, bytes.byteOffset + bytes.length);
  return new ort.Tensor(type, new Typed(data), dims);
}

function writeNpy(path, tensor) {
  const descr = Object.keys(DTYPES).find((d) => DTYPES[d][0] === tensor.type);
  const shape = tensor.dims.length === 1 ? `${tensor.dims[0]},` : tensor.dims.join(", ");
  let header = `{'descr': '${descr}', 'fortran_order': False, 'shape': (${shape}), }`;
  header = header.padEnd(Math.ceil((header.length + 11) / 64) * 64 - 11) + "\n"; // aligns the data to 64 bytes
  const prefix = Buffer.alloc(10);
  Buffer.from("\x93NUMPY\x01\x00", "latin1").copy(prefix);
  prefix.writeUInt16LE(header.length, 8);
  const data = tensor.data;
  writeFileSync(path, Buffer.concat([prefix, Buffer.from(header, "latin1"),
    Buffer.from(data.buffer, data.byteOffset, data.byteLength)]));
}

// VmHWM, not process.resourceUsage().maxRSS: Linux's maxRSS keeps the spawning process's peak across exec.
function peakRssMb() {
  const status = readFileSync("/proc/self/status", "latin1");
  return (Number(status.match(/^VmHWM:\s*(\d+) kB/m)[1]) * 1024) / 1e6;
}

async function timedMs(fn) {
  const start = performance.now();
  const result = await fn();
  return [performance.now() - start, result];
}

async function main() {
  const [model, inDir, outDir, threads, warmCalls] = process.argv.slice(2);
  const options = {
    intraOpNumThreads: Number(threads),
    interOpNumThreads: 1,
    executionMode: "sequential",
    graphOptimizationLevel: "all",
  };
  const [loadMs, session] = await timedMs(() => ort.InferenceSession.create(model, options));
  const feeds = Object.fromEntries(session.inputNames.map((name) => [name, readNpy(join(inDir, `${name}.npy`))]));
  const [coldMs, outputs] = await timedMs(() => session.run(feeds));
  let warmMs = Infinity;
  for (let i = 0; i < Number(warmCalls); i++) {
    warmMs = Math.min(warmMs, (await timedMs(() => session.run(feeds)))[0]);
  }
  for (const name of session.outputNames) writeNpy(join(outDir, `${name}.npy`), outputs[name]);
  console.log(JSON.stringify({ load_ms: loadMs, cold_ms: coldMs, warm_ms: warmMs, max_rss_mb: peakRssMb() }));
}

await main();
