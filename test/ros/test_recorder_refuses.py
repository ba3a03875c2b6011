"""bag_recorder refuses a parameter that would record nothing."""

import pytest


@pytest.mark.ros
def test_recorder_refuses_an_empty_topic_list(ros_graph, tmp_path):
    ros_graph.assert_refuses('bag_recorder', ['-p', 'topics:=[]',
                                              '-p', f'output:={tmp_path / "bag"}'], 'topics')
    assert not (tmp_path / 'bag').exists()
