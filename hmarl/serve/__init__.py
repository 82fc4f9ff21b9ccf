"""A user study in the browser (`hmarl serve STUDY.yaml`, docs/user-study.md): its file, its order of games,
its store and its server. Only the server needs the `web` extra; it is imported when `serve` runs."""
