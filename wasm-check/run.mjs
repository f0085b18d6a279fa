// Runs the wasm-check module's `determinism_hash` export under Node and compares it with
// the hash given as the second argument (hex, with or without 0x).
// Usage: node wasm-check/run.mjs path/to/wasm_check.wasm 0xd84ede8c31e29b27
import { readFileSync } from "node:fs";

const [path, expected] = process.argv.slice(2);
const { instance } = await WebAssembly.instantiate(readFileSync(path), {});
const started = Date.now();
const hash = BigInt.asUintN(64, instance.exports.determinism_hash());
const got = "0x" + hash.toString(16).padStart(16, "0");
console.log(`wasm32 state hash ${got} (${Date.now() - started} ms)`);
if (expected !== undefined && BigInt(expected.startsWith("0x") ? expected : "0x" + expected) !== hash) {
  console.error(`expected ${expected}`);
  process.exit(1);
}
