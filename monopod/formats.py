"""File formats the toolkit writes, by extension, in a module light enough for the command
line to check an output path before anything heavy (matplotlib, ffmpeg) is imported."""

ANIMATION_FORMATS = (".gif", ".mp4", ".html")
"""What monopod.animate writes: a GIF (pillow), an MP4 (ffmpeg) or one offline HTML page."""
