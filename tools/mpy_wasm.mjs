// Run a Python script under real MicroPython (the WebAssembly port, npm package
// @micropython/micropython-webassembly-pyscript, installed under build/npm by `make setup`).
//
//   node tools/mpy_wasm.mjs MODULE_DIR SCRIPT.py [INPUT_FILE]
//
// Every *.py of MODULE_DIR is copied into the interpreter's file system at /mod (first on
// sys.path); INPUT_FILE, if given, is at /input. The script's stdout goes to stdout; an
// uncaught exception exits with status 1.
import { readFileSync, readdirSync } from "node:fs";
import { join, dirname } from "node:path";
import { fileURLToPath } from "node:url";

const here = dirname(fileURLToPath(import.meta.url));
const pkg = join(here, "..", "build", "npm", "node_modules", "@micropython",
                 "micropython-webassembly-pyscript", "micropython.mjs");
const { loadMicroPython } = await import(pkg);

const [modDir, script, input] = process.argv.slice(2);
if (!modDir || !script) {
  process.stderr.write("usage: node tools/mpy_wasm.mjs MODULE_DIR SCRIPT.py [INPUT_FILE]\n");
  process.exit(2);
}
let out = "";
const mp = await loadMicroPython({
  heapsize: 64 * 1024 * 1024,
  stdout: (line) => { process.stdout.write(line + "\n"); },
  stderr: (line) => { process.stderr.write(line + "\n"); },
  linebuffer: true,
});
mp.FS.mkdir("/mod");
for (const f of readdirSync(modDir)) {
  if (f.endsWith(".py")) mp.FS.writeFile("/mod/" + f, readFileSync(join(modDir, f)));
}
if (input) mp.FS.writeFile("/input", readFileSync(input));
try {
  mp.runPython("import sys\nsys.path.insert(0, '/mod')\n" + readFileSync(script, "utf8"));
} catch (e) {
  process.stderr.write(String(e) + "\n");
  process.exit(1);
}
