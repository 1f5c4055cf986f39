# hadolint settings for the Dockerfile (`make lint-docker`).
ignored:
  # Debian package versions are not pinned: the bookworm archive drops old
  # versions, so pins would break the build; the base images are pinned instead.
  - DL3008
failure-threshold: info
