"""Live data: recordings followed as they are written, F/T sensors read off the network, analysed online."""
