// Runs the Khronos glTF validator (npm package gltf-validator) on each file named on the command
// line and prints one JSON line per file: {"file": ..., "report": <the validator's report>}.
// The package is found at $PTEXPACK_GLTF_VALIDATOR (its directory), else at
// <workspace>/target/npm/node_modules/gltf-validator, where .ci/run installs it (this file is
// crates/testkit/src/validate_gltf.mjs).
import { readFileSync } from "node:fs";
import { createRequire } from "node:module";
import { basename, dirname, join } from "node:path";
import { fileURLToPath } from "node:url";

const here = dirname(fileURLToPath(import.meta.url));
const pkg =
  process.env.PTEXPACK_GLTF_VALIDATOR ||
  join(here, "..", "..", "..", "target", "npm", "node_modules", "gltf-validator");
const require = createRequire(import.meta.url);
let validator;
try {
  validator = require(pkg);
} catch (e) {
  console.error(`gltf-validator not found at ${pkg}: ${e.message}`);
  process.exit(3);
}

for (const file of process.argv.slice(2)) {
  const bytes = new Uint8Array(readFileSync(file));
  // A .glb has no external resources; maxIssues 0 = report every issue.
  const report = await validator.validateBytes(bytes, {
    uri: basename(file),
    maxIssues: 0,
    externalResourceFunction: (uri) => Promise.reject(new Error(`no external resources: ${uri}`)),
  });
  console.log(JSON.stringify({ file, report }));
}
