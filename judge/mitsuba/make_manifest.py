#!/usr/bin/env python3
"""Point a capture manifest (format-spec/manifest.md) at another capture folder.

    python make_manifest.py SRC_MANIFEST CAPTURE_DIR -o OUT_MANIFEST [--absolute]

Copies SRC_MANIFEST, re-pointing the mesh at the same file and every stage's `images` (and
explicit probes' `image`) at CAPTURE_DIR/probes/<the same file name>. Paths are written
relative to OUT_MANIFEST's folder (the converter resolves them from there), or absolute with
--absolute. Brackets and Bundler probes are not rewritten.
"""

import argparse
import json
import os


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("src")
    ap.add_argument("capture")
    ap.add_argument("-o", "--out", required=True)
    ap.add_argument("--absolute", action="store_true")
    args = ap.parse_args()
    src_dir = os.path.dirname(os.path.abspath(args.src))
    out_dir = os.path.dirname(os.path.abspath(args.out))

    def place(p):
        p = os.path.abspath(p)
        return p if args.absolute else os.path.relpath(p, out_dir)

    def resolve(p):
        return p if os.path.isabs(p) else os.path.join(src_dir, p)

    with open(args.src, encoding="utf-8") as f:
        m = json.load(f)
    m["mesh"]["path"] = place(resolve(m["mesh"]["path"]))
    probes_dir = os.path.join(args.capture, "probes")
    for s in m.get("stages", []):
        imgs = s["images"]
        if isinstance(imgs, str):
            s["images"] = place(os.path.join(probes_dir, os.path.basename(imgs)))
        else:
            s["images"] = [place(os.path.join(probes_dir, os.path.basename(x))) for x in imgs]
    for p in m.get("probes", []):
        if "image" in p:
            p["image"] = place(os.path.join(probes_dir, os.path.basename(p["image"])))
    with open(args.out, "w", encoding="utf-8") as f:
        json.dump(m, f, indent=1)
        f.write("\n")


if __name__ == "__main__":
    main()
