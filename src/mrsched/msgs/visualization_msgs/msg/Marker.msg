# A shape for 3-D viewers (RViz, Foxglove).

int32 ARROW=0
int32 CUBE=1
int32 SPHERE=2
int32 CYLINDER=3
int32 LINE_STRIP=4
int32 LINE_LIST=5
int32 CUBE_LIST=6
int32 SPHERE_LIST=7
int32 POINTS=8
int32 TEXT_VIEW_FACING=9
int32 MESH_RESOURCE=10
int32 TRIANGLE_LIST=11

int32 ADD=0
int32 MODIFY=0
int32 DELETE=2
int32 DELETEALL=3

std_msgs/Header header
# namespace and id name the marker for later changes
string ns
int32 id
# one of the shape constants above
int32 type
# ADD, DELETE or DELETEALL
int32 action
geometry_msgs/Pose pose
geometry_msgs/Vector3 scale
std_msgs/ColorRGBA color
# how long the marker stays; 0 = until replaced
builtin_interfaces/Duration lifetime
bool frame_locked

# points and per-point colours of list and strip shapes
geometry_msgs/Point[] points
std_msgs/ColorRGBA[] colors

# text of TEXT_VIEW_FACING
string text

# MESH_RESOURCE only
string mesh_resource
bool mesh_use_embedded_materials
