// Khronos glTF validator on files Stride wrote: exits 1 on any error or warning.
// usage: node validate.mjs FILE.glb|FILE.gltf...
import { readFile } from 'node:fs/promises';
import path from 'node:path';
import { createRequire } from 'node:module';

const require = createRequire(import.meta.url);
const here = path.dirname(new URL(import.meta.url).pathname);
const validator = require(path.join(process.env.STRIDE_JS_MODULES || path.join(here, '../js/node_modules'), 'gltf-validator'));

let failed = false;
for (const file of process.argv.slice(2)) {
  const bytes = new Uint8Array(await readFile(file));
  const report = await validator.validateBytes(bytes, {
    uri: path.basename(file),
    maxIssues: 0,
    writeTimestamp: false,
    externalResourceFunction: (uri) =>
      readFile(path.join(path.dirname(file), decodeURIComponent(uri))).then((b) => new Uint8Array(b)),
  });
  const i = report.issues;
  console.log(`${file}: ${i.numErrors} errors, ${i.numWarnings} warnings, ${i.numInfos} infos, ` +
              `${i.numHints} hints; generator "${report.info.generator}", ` +
              `${report.info.animationCount} animation(s), ${report.info.totalVertexCount} vertices`);
  for (const m of i.messages.slice(0, 20)) console.log(`  ${m.severity === 0 ? 'error' : m.severity === 1 ? 'warning' : 'info'} ${m.code}: ${m.message} (${m.pointer || ''})`);
  if (i.numErrors > 0 || i.numWarnings > 0) failed = true;
}
process.exit(failed ? 1 : 0);
