"""The panel's tabs, one module each; :data:`TAB_CLASSES` is their order in the tab bar."""

from tagcast.viewer.tabs.editor import EditTab
from tagcast.viewer.tabs.file import FileTab
from tagcast.viewer.tabs.objects import ObjectsTab
from tagcast.viewer.tabs.render import RenderTab
from tagcast.viewer.tabs.segment import SegmentTab
from tagcast.viewer.tabs.slices import SlicesTab

TAB_CLASSES = (ObjectsTab, RenderTab, SlicesTab, SegmentTab, EditTab, FileTab)

__all__ = ["TAB_CLASSES", "ObjectsTab", "RenderTab", "SlicesTab", "SegmentTab", "EditTab", "FileTab"]
