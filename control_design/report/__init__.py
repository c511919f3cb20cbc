"""The reproduction report: sections format results as Markdown, CSV and figures."""

from .document import SECTIONS, reproduce
from .html import markdown_to_html

__all__ = ["reproduce", "SECTIONS", "markdown_to_html"]
