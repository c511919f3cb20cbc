"""The reproduction report: sections format results as Markdown, CSV and figures."""

from .document import SECTIONS, Section, reproduce
from .html import markdown_to_html

__all__ = ["reproduce", "SECTIONS", "Section", "markdown_to_html"]
