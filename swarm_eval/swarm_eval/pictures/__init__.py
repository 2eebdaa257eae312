"""Pictures of a swarm (`swarm-render`), one module per job.

`snapshot` holds one drawable swarm state, `drawing` draws it with matplotlib, `recorded`
reads a recorded run from a bag as a list of snapshots, `video` encodes frames as GIF or MP4,
`comparison` runs the three strategies headless and draws them side by side, and `cli` is the
command line.
"""
