"""Build a notebook from a plain-text cell list (markdown/code blocks).

Usage: python tools/nbbuild.py SRC.py OUT.ipynb
SRC holds cells separated by lines '# %% [markdown]' or '# %%'; markdown cells have
their lines prefixed with '# '. Outputs are never stored.
"""

import sys

import nbformat


def build(src: str):
    cells, kind, buf = [], None, []

    def flush():
        if kind is None:
            return
        text = "\n".join(buf).strip("\n")
        if kind == "md":
            text = "\n".join(line[2:] if line.startswith("# ") else line.lstrip("#") for line in text.splitlines())
            cells.append(nbformat.v4.new_markdown_cell(text))
        else:
            cells.append(nbformat.v4.new_code_cell(text))

    for line in src.splitlines():
        if line.startswith("# %% [markdown]"):
            flush()
            kind, buf = "md", []
        elif line.startswith("# %%"):
            flush()
            kind, buf = "code", []
        else:
            buf.append(line)
    flush()
    import hashlib

    for i, c in enumerate(cells):  # stable cell ids: rebuilding an unchanged source changes nothing
        c["id"] = hashlib.sha1(f"{i}:{c['cell_type']}:{c['source']}".encode()).hexdigest()[:8]
    nb = nbformat.v4.new_notebook(cells=cells)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nb.metadata["language_info"] = {"name": "python"}
    return nb


if __name__ == "__main__":
    src, out = sys.argv[1], sys.argv[2]
    nbformat.write(build(open(src).read()), out)
