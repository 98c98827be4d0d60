// Test helper (C++17, like the ROS bridge): records the live node's published points.
//
//   record_points TOPIC COUNT OUT.csv [TIMEOUT_S] [--panel TOPIC PANEL.csv]
//                 [--add TOPIC AFTER U V]
//
// Subscribes to TOPIC (sensor_msgs/PointCloud2 with x y z u v id visible), writes
// "stamp,id,u,v,visible,x,y,z" per point of each message, and exits 0 after COUNT messages, 1
// on the timeout (default 600 s). --panel: also records the sensor_msgs/Image messages of a
// topic as "stamp,width,height,encoding,step,mean" (mean: of every byte). --add: once AFTER
// point clouds have arrived, publishes a geometry_msgs/PointStamped (x = U, y = V) on TOPIC.
#include <geometry_msgs/PointStamped.h>
#include <ros/ros.h>
#include <sensor_msgs/Image.h>
#include <sensor_msgs/PointCloud2.h>
#include <sensor_msgs/point_cloud2_iterator.h>

#include <cstdio>
#include <string>

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr,
                 "usage: record_points TOPIC COUNT OUT.csv [TIMEOUT_S] [--panel TOPIC "
                 "PANEL.csv] [--add TOPIC AFTER U V]\n");
    return 2;
  }
  const std::string topic = argv[1], out = argv[3];
  const int count = std::stoi(argv[2]);
  double timeout = 600.0;
  std::string panel_topic, panel_out, add_topic;
  int add_after = 0;
  double add_u = 0, add_v = 0;
  for (int i = 4; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--panel" && i + 2 < argc) {
      panel_topic = argv[++i];
      panel_out = argv[++i];
    } else if (a == "--add" && i + 4 < argc) {
      add_topic = argv[++i];
      add_after = std::stoi(argv[++i]);
      add_u = std::stod(argv[++i]);
      add_v = std::stod(argv[++i]);
    } else if (i == 4) {
      timeout = std::stod(a);
    } else {
      std::fprintf(stderr, "record_points: unknown argument %s\n", a.c_str());
      return 2;
    }
  }
  int rargc = 0;
  ros::init(rargc, nullptr, "record_points", ros::init_options::AnonymousName);
  const auto start = ros::WallTime::now();
  while (!ros::master::check()) {
    if ((ros::WallTime::now() - start).toSec() > timeout) return 1;
    ros::WallDuration(0.1).sleep();
  }
  std::FILE* f = std::fopen(out.c_str(), "w");
  if (!f) return 1;
  std::fprintf(f, "stamp,id,u,v,visible,x,y,z\n");
  int received = 0;
  ros::NodeHandle nh;
  std::FILE* pf = nullptr;
  ros::Subscriber panel_sub;
  if (!panel_topic.empty()) {
    pf = std::fopen(panel_out.c_str(), "w");
    if (!pf) return 1;
    std::fprintf(pf, "stamp,width,height,encoding,step,mean\n");
    panel_sub = nh.subscribe<sensor_msgs::Image>(
        panel_topic, 100, [&](const sensor_msgs::ImageConstPtr& m) {
          double sum = 0;
          for (const auto b : m->data) sum += b;
          std::fprintf(pf, "%.6f,%u,%u,%s,%u,%.3f\n", m->header.stamp.toSec(), m->width, m->height,
                       m->encoding.c_str(), m->step,
                       m->data.empty() ? 0.0 : sum / static_cast<double>(m->data.size()));
          std::fflush(pf);
        });
  }
  ros::Publisher add_pub;
  bool added = false;
  if (!add_topic.empty()) add_pub = nh.advertise<geometry_msgs::PointStamped>(add_topic, 1, true);
  const auto sub = nh.subscribe<sensor_msgs::PointCloud2>(
      topic, 100, [&](const sensor_msgs::PointCloud2ConstPtr& c) {
        sensor_msgs::PointCloud2ConstIterator<float> x(*c, "x"), y(*c, "y"), z(*c, "z"), u(*c, "u"),
            v(*c, "v");
        sensor_msgs::PointCloud2ConstIterator<std::uint32_t> id(*c, "id");
        sensor_msgs::PointCloud2ConstIterator<std::uint8_t> vis(*c, "visible");
        for (std::size_t k = 0; k < std::size_t{c->width} * c->height; ++k) {
          std::fprintf(f, "%.6f,%u,%.9g,%.9g,%d,%.9g,%.9g,%.9g\n", c->header.stamp.toSec(), *id, *u,
                       *v, static_cast<int>(*vis), *x, *y, *z);
          ++x, ++y, ++z, ++u, ++v, ++id, ++vis;
        }
        std::fflush(f);
        ++received;
      });
  std::printf("record_points: subscribed to %s\n", topic.c_str());
  std::fflush(stdout);
  while (ros::ok() && received < count) {
    if ((ros::WallTime::now() - start).toSec() > timeout) break;
    ros::spinOnce();
    if (!add_topic.empty() && !added && received >= add_after) {
      geometry_msgs::PointStamped p;  // latched: a subscriber connecting later still gets it
      p.header.stamp = ros::Time::now();
      p.point.x = add_u;
      p.point.y = add_v;
      add_pub.publish(p);
      added = true;
      std::printf("record_points: added (%g, %g) on %s after %d clouds\n", add_u, add_v,
                  add_topic.c_str(), received);
      std::fflush(stdout);
    }
    ros::WallDuration(0.01).sleep();
  }
  // Panels published with the last clouds may still be on their way.
  for (int k = 0; pf && k < 100; ++k) {
    ros::spinOnce();
    ros::WallDuration(0.01).sleep();
  }
  std::fclose(f);
  if (pf) std::fclose(pf);
  return received >= count ? 0 : 1;
}
