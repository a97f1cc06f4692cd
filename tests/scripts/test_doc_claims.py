"""The documentation does not repeat a statement that was corrected once
(tests/data/docs/retired_claims.txt): each retired phrase, matched case-insensitively
and across line breaks, is named with its page, line and the reason it is wrong."""
import re
import sys
from pathlib import Path


def retired(path):
    for line in Path(path).read_text(encoding="utf-8").splitlines():
        if line.strip() and not line.startswith("#"):
            phrase, _, why = line.partition("|")
            yield phrase.strip(), why.strip()


def main(claims, pages):
    found = []
    for page in pages:
        text = Path(page).read_text(encoding="utf-8")
        for phrase, why in retired(claims):
            pattern = r"\s+".join(re.escape(w) for w in phrase.split())
            for m in re.finditer(pattern, text, flags=re.IGNORECASE):
                line = text.count("\n", 0, m.start()) + 1
                found.append(f"{page}:{line}: '{phrase}': {why}")
    for f in found:
        print(f, file=sys.stderr)
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], sys.argv[2:]))
