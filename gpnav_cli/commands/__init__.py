"""One thin module per command: parse options, call the library, print."""
