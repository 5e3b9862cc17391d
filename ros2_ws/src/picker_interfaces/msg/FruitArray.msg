std_msgs/Header header
Fruit[] fruits
