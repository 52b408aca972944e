"""``python -m align_agent.config [--write README.md]``: the README's generated key
tables, printed or written in place between their markers."""

import sys

from .model import KEYS_BEGIN, KEYS_END, keys_markdown
from .sections import write_tables

if len(sys.argv) == 3 and sys.argv[1] == "--write":
    write_tables(sys.argv[2], keys_markdown(), KEYS_BEGIN, KEYS_END)
else:
    print(keys_markdown())
