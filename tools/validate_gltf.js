// Validate one .glb/.gltf with the Khronos glTF validator and print its report as JSON on stdout.
// Usage: node tools/validate_gltf.js FILE   (exit 0 when the validator ran, whatever it found; 1 otherwise)
"use strict";
const fs = require("fs");
const path = require("path");
const validator = require("gltf-validator");

const file = process.argv[2];
if (!file) {
  console.error("usage: node validate_gltf.js FILE.glb|FILE.gltf");
  process.exit(1);
}
const full = path.resolve(file);
validator
  .validateBytes(new Uint8Array(fs.readFileSync(full)), {
    uri: path.basename(full),
    maxIssues: 100,
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        fs.readFile(path.resolve(path.dirname(full), decodeURIComponent(uri)), (err, data) =>
          err ? reject(err.toString()) : resolve(data));
      }),
  })
  .then((report) => {
    process.stdout.write(JSON.stringify(report) + "\n");
  }, (err) => {
    console.error(String(err));
    process.exit(1);
  });
