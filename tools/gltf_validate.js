#!/usr/bin/env node
// Run the Khronos glTF-Validator (npm gltf-validator, installed by .ci/run into .ci/node_modules)
// on each file given; print one JSON line per file: {"file", "errors", "warnings", "infos", "messages"}.
// External resources (a .gltf's .bin and images) are read from the file's own folder.
"use strict";
const fs = require("fs");
const path = require("path");
const here = path.dirname(__filename);
const validator = require(path.join(here, "..", ".ci", "node_modules", "gltf-validator"));

async function one(file) {
  const data = fs.readFileSync(file);
  const report = await validator.validateBytes(new Uint8Array(data), {
    uri: path.basename(file),
    maxIssues: 0,
    externalResourceFunction: (uri) => new Promise((resolve, reject) => {
      fs.readFile(path.resolve(path.dirname(file), decodeURIComponent(uri)), (err, d) => err ? reject(err.toString()) : resolve(new Uint8Array(d)));
    }),
  });
  const msgs = report.issues.messages.map((m) => ({ code: m.code, severity: m.severity, pointer: m.pointer || null, message: m.message }));
  return { file, errors: report.issues.numErrors, warnings: report.issues.numWarnings, infos: report.issues.numInfos, messages: msgs };
}

(async () => {
  let rc = 0;
  for (const f of process.argv.slice(2)) {
    try {
      process.stdout.write(JSON.stringify(await one(f)) + "\n");
    } catch (e) {
      process.stdout.write(JSON.stringify({ file: f, errors: -1, failure: String(e) }) + "\n");
      rc = 1;
    }
  }
  process.exitCode = rc;  // not process.exit(): that would cut a long report off unflushed
})();
