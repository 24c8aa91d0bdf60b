"""Line numbers of the keys and array items of a TOML text.

tomllib gives values but no positions, and a config error must name the line.
This scanner walks the same text (already accepted by tomllib, so it may be
lenient) and returns {path: line}, where a path is a tuple of keys and array
indices: ("components", "plant", "fmu") or ("connections", 2).
"""

import tomllib

_BARE = set("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789_-")


class _Scanner:
    def __init__(self, text):
        self.s = text
        self.i = 0
        self.line = 1
        self.lines = {}
        self.aot = {}  # array-of-tables path -> number of tables seen

    # -- low level ---------------------------------------------------------
    def peek(self, n=1):
        return self.s[self.i:self.i + n]

    def advance(self, n=1):
        chunk = self.s[self.i:self.i + n]
        self.line += chunk.count("\n")
        self.i += n

    def skip_space(self, newlines):
        while self.i < len(self.s):
            c = self.s[self.i]
            if c in " \t\r" or (newlines and c == "\n"):
                self.advance()
            elif c == "#":
                while self.i < len(self.s) and self.s[self.i] != "\n":
                    self.i += 1
            else:
                return

    def skip_string(self):
        for quote in ('"""', "'''", '"', "'"):
            if self.s.startswith(quote, self.i):
                break
        start = self.i
        self.advance(len(quote))
        while self.i < len(self.s):
            if quote[0] == '"' and self.s[self.i] == "\\":
                self.advance(2)
            elif self.s.startswith(quote, self.i):
                self.advance(len(quote))
                # a multi-line string may end with up to two extra quotes
                while len(quote) == 3 and self.s.startswith(quote[0], self.i):
                    self.advance()
                return self.s[start:self.i]
            else:
                self.advance()
        return self.s[start:self.i]

    # -- keys --------------------------------------------------------------
    def key(self):
        parts = []
        while True:
            self.skip_space(False)
            if self.peek() in ('"', "'"):
                raw = self.skip_string()
                parts.append(tomllib.loads("k = " + raw)["k"])
            else:
                start = self.i
                while self.i < len(self.s) and self.s[self.i] in _BARE:
                    self.i += 1
                parts.append(self.s[start:self.i])
            self.skip_space(False)
            if self.peek() == ".":
                self.advance()
                continue
            return parts

    def resolve(self, keys, array_table):
        """Table header keys -> path, inserting the index of each array of tables."""
        path = []
        for n, k in enumerate(keys):
            path.append(k)
            last = n == len(keys) - 1
            if last and array_table:
                idx = self.aot.get(tuple(path), 0)
                self.aot[tuple(path)] = idx + 1
                path.append(idx)
            elif tuple(path) in self.aot:
                path.append(self.aot[tuple(path)] - 1)
        return tuple(path)

    # -- values ------------------------------------------------------------
    def value(self, path):
        self.lines.setdefault(path, self.line)
        c = self.peek()
        if c in ('"', "'"):
            self.skip_string()
        elif c == "[":
            self.advance()
            n = 0
            while True:
                self.skip_space(True)
                if self.peek() in ("]", ""):
                    self.advance()
                    return
                self.value(path + (n,))
                n += 1
                self.skip_space(True)
                if self.peek() == ",":
                    self.advance()
        elif c == "{":
            self.advance()
            while True:
                self.skip_space(False)
                if self.peek() in ("}", ""):
                    self.advance()
                    return
                self.key_value(path)
                self.skip_space(False)
                if self.peek() == ",":
                    self.advance()
        else:
            while self.i < len(self.s) and self.s[self.i] not in ",]}\n#":
                self.i += 1

    def key_value(self, table):
        line = self.line
        path = table + tuple(self.key())
        self.lines.setdefault(path, line)
        for n in range(len(table) + 1, len(path)):  # dotted keys define tables
            self.lines.setdefault(path[:n], line)
        if self.peek() == "=":
            self.advance()
        self.skip_space(False)
        self.value(path)

    def document(self):
        table = ()
        while True:
            self.skip_space(True)
            if self.i >= len(self.s):
                return self.lines
            if self.peek() == "[":
                array_table = self.peek(2) == "[["
                self.advance(2 if array_table else 1)
                line = self.line
                keys = self.key()
                self.advance(2 if array_table else 1)
                table = self.resolve(keys, array_table)
                self.lines[table] = line
                for n in range(1, len(table)):
                    self.lines.setdefault(table[:n], line)
            else:
                self.key_value(table)


def key_lines(text):
    """{path: line} for every key, table and array item of a TOML text."""
    return _Scanner(text).document()


def line_of(lines, path):
    """The line of path, or of its nearest located parent; None if unknown."""
    path = tuple(path)
    while path:
        if path in lines:
            return lines[path]
        path = path[:-1]
    return None
